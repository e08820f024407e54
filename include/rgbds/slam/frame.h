#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/features/feature_matching.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/optim/dense_depth_alignment.h"
#include "rgbds/slam/optim/rgbd_observation.h"

namespace rgbds::slam {

class KeyFrame;
class MapPoint;

// What every frame of a sequence shares: the camera, its RGB-D model and the ORB scale tables.
// Immutable once built.
struct FrameCalibration {
  PinholeCamera camera;          // raw (distorted) images
  RgbdIntrinsics intrinsics;     // undistorted pinhole + bf
  features::ImageBounds bounds;  // of the undistorted image
  double th_depth = 3.2;  // metres: keypoints closer than this are "close" (ORB-SLAM's split)
  int levels = 8;
  double scale_factor = 1.2;
  double log_scale_factor = 0.0;
  std::vector<float> scale_factors;
  std::vector<float> level_sigma2;
  std::vector<float> inverse_level_sigma2;
  // Depth-aware weights (Tracking.depthWeights): a keypoint's depth enters pose optimisation and
  // bundle adjustment as a disparity with the noise model's sigma, not as a pixel coordinate.
  bool depth_weights = true;
  DepthNoiseModel depth_noise;

  // The disparity information of a keypoint with this depth (metres): 1 / sigma_d^2 with
  // sigma_d = bf sigma_z(z) / z^2 pixels; 0 without depth-aware weights or depth.
  double DisparityInformation(float depth) const;

  // From the camera of the images, Stereo.b and Stereo.ThDepth (ORB-SLAM3: the close/far split
  // is at ThDepth baselines) and the extractor's scale tables.
  // `depth_weights` and `depth_noise` as above (Tracking.depthWeights, the noise model).
  static std::shared_ptr<const FrameCalibration> Make(const PinholeCamera& camera, double baseline,
                                                      double th_depth_baselines,
                                                      const features::OrbExtractor& extractor,
                                                      bool depth_weights = true,
                                                      const DepthNoiseModel& depth_noise = {});
};

// Keypoints of one image with their depths: immutable once built, shared by a frame and the
// keyframe made from it.
struct FrameFeatures {
  std::vector<cv::KeyPoint> keypoints;       // raw image positions, level 0
  std::vector<Eigen::Vector2f> undistorted;  // undistorted positions
  std::vector<float> depth;                  // metres at the raw keypoint position; <= 0: none
  std::vector<float> u_right;                // u - bf / depth, where HasDepth (it can be negative)
  cv::Mat descriptors;                       // N x 32 CV_8U
  features::FeatureGrid grid;                // over the undistorted positions
  // A 32 x 24 blurred grey thumbnail, zero mean and unit norm (CV_32F): its dot product with
  // another ranks keyframes for relocalisation until a vocabulary is available.
  cv::Mat thumbnail;

  std::size_t size() const { return keypoints.size(); }
  bool HasDepth(std::size_t i) const { return depth[i] > 0.0f; }
  // The keypoint back-projected with its depth into the camera frame (HasDepth(i) must hold).
  Eigen::Vector3d PointInCamera(std::size_t i, const PinholeCamera& camera) const;
};

// Extracts ORB features from an RGB (CV_8UC3) or grey image and looks their depth up in `depth`
// (CV_32F metres, same size as the image; may be empty: no depth). Non-finite or non-positive
// depth is missing.
std::shared_ptr<const FrameFeatures> ExtractFrameFeatures(const FrameCalibration& calibration,
                                                          features::OrbExtractor* extractor,
                                                          const cv::Mat& image,
                                                          const cv::Mat& depth);

// The keypoints' bag of words, with the direct index two levels below the vocabulary's root
// (ORB-SLAM's level for its 6-level vocabulary).
features::BagOfWords ComputeBagOfWords(const features::Vocabulary& vocabulary,
                                       const FrameFeatures& features);

// The tracker's view of the current frame. Owned by the tracking thread only.
struct Frame {
  std::int64_t id = 0;          // issued by the tracker, consecutive
  std::size_t frame_index = 0;  // position in the dataset
  double timestamp = 0.0;
  std::shared_ptr<const FrameCalibration> calibration;
  std::shared_ptr<const FrameFeatures> features;
  std::vector<std::shared_ptr<MapPoint>> map_points;  // per keypoint, null when unmatched
  std::vector<bool> outlier;                          // per keypoint, after pose optimisation
  std::optional<Pose> T_cam_world;
  KeyFrame* reference_keyframe = nullptr;

  std::size_t size() const { return features->size(); }
  Eigen::Vector3d CameraCentre() const { return T_cam_world->inverse().translation(); }
  // Drops the matches flagged as outliers; returns how many matches remain.
  int DiscardOutliers();
  // Drops every match (and outlier flag).
  void ClearMatches();
};

}  // namespace rgbds::slam

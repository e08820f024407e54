#pragma once

// Hand-built calibrations, features and keyframes for the map database, geometry and local mapper
// tests: every keypoint is placed exactly where a chosen world point projects, so that the
// expected geometry is known without running the ORB extractor.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/features/feature_matching.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/slam/frame.h"
#include "rgbds/slam/keyframe.h"
#include "rgbds/slam/map.h"

namespace rgbds::slam::test_support {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr double kFocal = 500.0;
constexpr double kBaseline = 0.08;          // Stereo.b: bf = 40
constexpr double kThDepthBaselines = 40.0;  // Stereo.ThDepth: close points under 3.2 m

inline PinholeCamera TestCamera() {
  return PinholeCamera(kWidth, kHeight, kFocal, kFocal, 319.5, 239.5);
}

// The default extractor's scale tables (8 levels, factor 1.2).
inline std::shared_ptr<const FrameCalibration> TestCalibration() {
  const features::OrbExtractor extractor{features::OrbExtractorOptions{}};
  return FrameCalibration::Make(TestCamera(), kBaseline, kThDepthBaselines, extractor);
}

// One keypoint of a hand-built frame.
struct KeypointSpec {
  Eigen::Vector2f pixel = Eigen::Vector2f::Zero();  // undistorted = raw (no distortion)
  float depth = -1.0f;                              // <= 0: none
  int level = 0;
  cv::Mat descriptor;  // 1 x 32 CV_8U
};

inline std::shared_ptr<const FrameFeatures> MakeFeatures(const FrameCalibration& calibration,
                                                         const std::vector<KeypointSpec>& specs) {
  auto features = std::make_shared<FrameFeatures>();
  features->descriptors = cv::Mat(static_cast<int>(specs.size()), 32, CV_8U);
  std::vector<int> levels;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const KeypointSpec& spec = specs[i];
    cv::KeyPoint keypoint(spec.pixel.x(), spec.pixel.y(),
                          31.0f * calibration.scale_factors[static_cast<std::size_t>(spec.level)]);
    keypoint.octave = spec.level;
    keypoint.angle = 0.0f;
    features->keypoints.push_back(keypoint);
    features->undistorted.push_back(spec.pixel);
    features->depth.push_back(spec.depth);
    features->u_right.push_back(spec.depth > 0.0f
                                    ? spec.pixel.x() -
                                          static_cast<float>(calibration.intrinsics.bf) / spec.depth
                                    : -1.0f);
    spec.descriptor.copyTo(features->descriptors.row(static_cast<int>(i)));
    levels.push_back(spec.level);
  }
  features->grid = features::FeatureGrid(features->undistorted, levels, calibration.bounds);
  return features;
}

// A keyframe with the given features at T_cam_world; its id comes from the map.
inline std::shared_ptr<KeyFrame> MakeKeyFrame(Map* map,
                                              std::shared_ptr<const FrameCalibration> calibration,
                                              std::shared_ptr<const FrameFeatures> features,
                                              const Pose& T_cam_world) {
  Frame frame;
  const std::int64_t id = map->NextKeyFrameId();
  frame.id = id;
  frame.frame_index = static_cast<std::size_t>(id);
  frame.timestamp = static_cast<double>(id);
  frame.calibration = std::move(calibration);
  frame.features = std::move(features);
  frame.map_points.assign(frame.size(), nullptr);
  frame.outlier.assign(frame.size(), false);
  frame.T_cam_world = T_cam_world;
  return std::make_shared<KeyFrame>(id, frame, KeyFrameImages{});
}

// Random 256-bit descriptors: two of them differ in about 128 bits, far above the matchers'
// thresholds (50 and 100), so that no hand-built keypoint matches another point's by accident.
class DescriptorSource {
 public:
  explicit DescriptorSource(std::uint32_t seed) : random_(seed) {}
  cv::Mat Next() {
    cv::Mat descriptor(1, 32, CV_8U);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int b = 0; b < 32; ++b)
      descriptor.at<std::uint8_t>(0, b) = static_cast<std::uint8_t>(byte(random_));
    return descriptor;
  }

 private:
  std::mt19937 random_;
};

// `descriptor` with bits [first_bit, first_bit + count) flipped.
inline cv::Mat FlipBits(const cv::Mat& descriptor, int first_bit, int count) {
  cv::Mat flipped = descriptor.clone();
  for (int bit = first_bit; bit < first_bit + count; ++bit) {
    flipped.at<std::uint8_t>(0, bit / 8) ^= static_cast<std::uint8_t>(1u << (bit % 8));
  }
  return flipped;
}

// Keypoints at the exact projections of `points_world` seen from T_cam_world, with their depth
// (or none), all at `level`, with the given descriptors (one per point).
inline std::vector<KeypointSpec> ProjectedKeypoints(
    const FrameCalibration& calibration, const Pose& T_cam_world,
    const std::vector<Eigen::Vector3d>& points_world, const std::vector<cv::Mat>& descriptors,
    bool with_depth, int level = 0) {
  const RgbdIntrinsics& k = calibration.intrinsics;
  std::vector<KeypointSpec> specs;
  for (std::size_t i = 0; i < points_world.size(); ++i) {
    const Eigen::Vector3d p_cam = T_cam_world * points_world[i];
    KeypointSpec spec;
    spec.pixel = Eigen::Vector2f(static_cast<float>(k.fx * p_cam.x() / p_cam.z() + k.cx),
                                 static_cast<float>(k.fy * p_cam.y() / p_cam.z() + k.cy));
    spec.depth = with_depth ? static_cast<float>(p_cam.z()) : -1.0f;
    spec.level = level;
    spec.descriptor = descriptors[i];
    specs.push_back(spec);
  }
  return specs;
}

// A camera at `centre` looking along +z (OpenCV axes, no rotation).
inline Pose CameraAt(const Eigen::Vector3d& centre) {
  return MakePose(Eigen::Matrix3d::Identity(), -centre);
}

}  // namespace rgbds::slam::test_support

#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/slam/optim/dense_depth_alignment.h"
#include "rgbds/slam/optim/rgbd_observation.h"

namespace rgbds::slam {

// One 2D-3D correspondence of the pose-only problem.
struct PoseObservation {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();  // the map point (held fixed)
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();    // the undistorted keypoint
  std::optional<double> u_right;  // the keypoint's virtual right coordinate; empty: no depth (mono)
  double information = 1.0;       // 1 / sigma^2 of the keypoint's pyramid level
  // 1 / sigma^2 (pixels^-2) of the measured disparity u - u_right = bf / z, from the depth noise
  // model; 0: u_right is weighted like the keypoint, by `information` (ORB-SLAM's weighting).
  double disparity_information = 0.0;
  // In: an observation already known to be an outlier is left out from the start (of the first
  // round; like every observation it is re-classified after each round, so it can come back).
  // Out: whether its last chi-square exceeded the threshold (or the point is behind the camera).
  bool outlier = false;
};

struct PoseOptimizationOptions {
  // ORB-SLAM's scheme: `rounds` solves of `iterations_per_round` Levenberg-Marquardt iterations;
  // after each, observations above the chi-square threshold are excluded from the next one (and
  // readmitted when they fall back below); the robust (Huber) loss is dropped in the last round.
  // The rounds stop early when fewer than 3 observations are left in.
  int rounds = 4;
  int iterations_per_round = 10;
  double huber_mono = 2.447651936;  // sqrt(kChi2Mono)
  double huber_rgbd = 2.795513;     // sqrt(kChi2Rgbd)
  // With depth-aware weights (observations with a disparity information): before each round the
  // normalised disparity residuals of the observations whose (u, v) fits (2-dof chi-square under
  // 5.991) give a robust spread s = 1.4826 median |e|; where s > 1 (the frame's depths disagree
  // with the map more than the sensor model says: colour and depth taken apart in fast motion,
  // keypoints on depth edges) the depth sigmas of this solve are scaled by s, so that the frame
  // keeps its matches instead of rejecting them as outliers. Needs 10 such observations.
  bool adaptive_depth_noise = true;
  void Check() const;
};

struct PoseOptimizationResult {
  int inliers = 0;   // observations below the threshold after the last round
  int outliers = 0;  // the rest
  // Points of the dense depth term in its last round (0: no term, or too few associated).
  int dense_correspondences = 0;
  // The depth sigmas' scale in the last round (adaptive_depth_noise; 1: the sensor model's).
  double depth_noise_scale = 1.0;
};

// Refines T_cam_world from 2D-3D (and depth) correspondences with Ceres; `observations` gets the
// final outlier flags. With fewer than 3 observations the pose is left unchanged and every
// observation is reported as an outlier. With `dense` (may be null), each round also has the dense
// depth term (dense_depth_alignment.h), re-associated at the round's starting pose; it never
// decides the outlier flags. Thread-safe (no shared state); single-threaded solve.
PoseOptimizationResult OptimizePose(const RgbdIntrinsics& intrinsics,
                                    std::vector<PoseObservation>* observations, Pose* T_cam_world,
                                    const PoseOptimizationOptions& options = {},
                                    const DenseDepthTerm* dense = nullptr);

}  // namespace rgbds::slam

#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/slam/optim/rgbd_observation.h"

namespace rgbds::slam {

// A bundle-adjustment problem as plain data, so the solver does not touch the map (the caller
// copies the window out under the map's lock, solves without it, and writes back).
struct BundleKeyFrame {
  std::int64_t id = -1;  // the caller's id, untouched
  Pose T_cam_world = Pose::Identity();
  bool fixed = false;  // held constant (keyframes that see the window's points from outside it)
};

struct BundlePoint {
  std::int64_t id = -1;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
};

struct BundleObservation {
  int keyframe = -1;                                // index into BundleProblem::keyframes
  int point = -1;                                   // index into BundleProblem::points
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // undistorted keypoint
  std::optional<double> u_right;  // the keypoint's virtual right coordinate; empty: no depth (mono)
  double information = 1.0;       // 1 / sigma^2 of the keypoint's level
  // As PoseObservation::disparity_information (0: ORB-SLAM's weighting of u_right).
  double disparity_information = 0.0;
  bool outlier = false;  // out: chi-square above threshold or behind the camera after the solve
};

struct BundleProblem {
  std::vector<BundleKeyFrame> keyframes;
  std::vector<BundlePoint> points;
  std::vector<BundleObservation> observations;
};

struct BundleAdjustmentOptions {
  // ORB-SLAM's local BA: `first_iterations` with the Huber loss, then observations above the
  // chi-square threshold (or behind the camera) are dropped and `second_iterations` more run
  // without them, still with the Huber loss (quadratic for every observation that stays, as
  // long as it stays under the threshold). Outlier flags are computed on the final estimate over
  // every observation.
  int first_iterations = 5;
  int second_iterations = 10;
  double huber_mono = 2.447651936;  // sqrt(kChi2Mono)
  double huber_rgbd = 2.795513;     // sqrt(kChi2Rgbd)
  int threads = 1;
  // Checked between iterations; when it becomes true the solve stops early (result.aborted) and
  // the estimate reached so far is returned.
  const std::atomic<bool>* abort = nullptr;
  void Check() const;
};

struct BundleAdjustmentResult {
  // 0.5 * sum of Huber-robustified chi-squares over every observation (also the dropped ones, so
  // that the two are comparable), before and after the solve.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int outliers = 0;
  bool aborted = false;
};

// Solves over the non-fixed keyframe poses and every observed point (Schur complement with the
// points eliminated; dense Cholesky of the reduced camera matrix up to 100 free keyframes, where
// it measured faster, sparse Cholesky from SuiteSparse above when Ceres has it). Throws
// rgbds::Error for an observation whose indices are out of range, non-finite input or bad
// options. With no free keyframe and no point it returns at once.
BundleAdjustmentResult LocalBundleAdjustment(const RgbdIntrinsics& intrinsics,
                                             BundleProblem* problem,
                                             const BundleAdjustmentOptions& options = {});

}  // namespace rgbds::slam

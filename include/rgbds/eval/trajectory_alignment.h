#pragma once

#include <string>

#include <Eigen/Core>

#include "rgbds/core/pose.h"

namespace rgbds {

// How an estimated trajectory is brought into the reference frame before absolute errors are
// measured.
enum class AlignmentKind {
  // Rotation and translation, no scale: TUM's evaluate_ate.py (Horn's closed form) and
  // `evo_ape tum -a`. The right choice for RGB-D, whose depth fixes the scale.
  kSE3,
  // Rotation, translation and one scale factor: `evo_ape tum -as`. For monocular estimates, whose
  // scale is arbitrary; on RGB-D it hides a scale error.
  kSim3,
  // The estimate as given (`evo_ape tum` without -a): for trajectories already expressed in the
  // reference frame, e.g. a system started at the ground-truth pose.
  kNone,
};

// "se3", "sim3", "none".
std::string AlignmentName(AlignmentKind kind);
// Inverse of AlignmentName; throws rgbds::Error naming the value and the accepted names.
AlignmentKind ParseAlignmentKind(const std::string& name);

// The similarity transform taking estimate coordinates to reference coordinates:
//   p_reference = scale * R * p_estimate + t,   (R, t) = T_reference_estimate.
struct TrajectoryAlignment {
  AlignmentKind kind = AlignmentKind::kNone;
  Pose T_reference_estimate = Pose::Identity();
  double scale = 1.0;  // exactly 1 unless kind is kSim3

  // scale * R * p_estimate + t.
  Eigen::Vector3d Apply(const Eigen::Vector3d& p_estimate) const;
  // A camera pose of the estimate (T_world_cam in the estimate's world) in the reference world:
  // rotation R * R_world_cam, position Apply(t_world_cam), as evo's scale-then-transform does.
  Pose Apply(const Pose& T_world_cam) const;
};

// Least-squares alignment of corresponding positions (column k of each matrix): minimises
//   sum_k |scale * R * estimated_k + t - reference_k|^2
// over R in SO(3), t and, for kSim3, scale > 0, in closed form (Umeyama 1991; for kSE3 the problem
// Horn's closed form solves in evaluate_ate.py, with the same optimum). The sign correction of the
// SVD rules out reflections, so R is a proper rotation even for mirrored data. kNone returns the
// identity. Throws rgbds::Error when the matrices differ in size, for kSE3 / kSim3 with fewer
// than 3 positions, and for kSim3 when all estimated positions coincide (no scale is defined).
TrajectoryAlignment AlignPositions(const Eigen::Matrix3Xd& estimated_positions,
                                   const Eigen::Matrix3Xd& reference_positions, AlignmentKind kind);

}  // namespace rgbds

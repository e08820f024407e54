#pragma once

#include <array>

#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "rgbds/core/pose.h"

namespace rgbds::slam {

// The pose T_cam_world as one Ceres parameter block of 7 doubles: [qx qy qz qw tx ty tz], the
// unit quaternion of R_cam_world in Eigen's coefficient order followed by t_cam_world.
//
// Why this and not a custom SE(3) manifold: one block per pose keeps the Schur structure simple
// (one camera block per keyframe), the cost functions can give honest ambient Jacobians (so every
// one is checked against autodiff), and Ceres's own manifolds are already tested. The update is
// R <- Exp(delta_rotation) * R (Ceres's EigenQuaternionManifold multiplies on the left; its
// tangent is half the rotation vector) and t <- t + delta_translation; 6 degrees of freedom.
constexpr int kPoseParameterSize = 7;
using PoseParameters = std::array<double, kPoseParameterSize>;
using PoseManifold =
    ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;

inline PoseParameters ToPoseParameters(const Pose& T_cam_world) {
  const Eigen::Quaterniond rotation(T_cam_world.linear());
  const Eigen::Vector3d& translation = T_cam_world.translation();
  return {rotation.x(),    rotation.y(),    rotation.z(),   rotation.w(),
          translation.x(), translation.y(), translation.z()};
}

inline Pose FromPoseParameters(const PoseParameters& parameters) {
  return MakePose(Eigen::Quaterniond(parameters[3], parameters[0], parameters[1], parameters[2]),
                  Eigen::Vector3d(parameters[4], parameters[5], parameters[6]));
}

}  // namespace rgbds::slam

#pragma once

#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "cost_functions.h"
#include "pose_parameterization.h"
#include "rgbds/slam/optim/dense_depth_alignment.h"

namespace rgbds::slam {

// The dense depth term as one residual block over the pose: residual k is
// sqrt_weight_k * (n_world_k . p_world_k - offset_k), with p_world = R_cam_world^T (p_cam -
// t_cam_world). Since n^T R^T x = (R n)^T x, it is evaluated as (R n_world) . (p_cam - t) - offset,
// whose Jacobian in the pose block's ambient coordinates is (p_cam - t)^T d(R n)/dq for the
// quaternion and -(R n)^T for the translation. One block for all the points keeps Ceres's
// per-block overhead out of a term with thousands of residuals.
class DensePointToPlaneCost final : public ceres::CostFunction {
 public:
  explicit DensePointToPlaneCost(std::vector<DenseCorrespondence> correspondences)
      : correspondences_(std::move(correspondences)) {
    set_num_residuals(static_cast<int>(correspondences_.size()));
    mutable_parameter_block_sizes()->push_back(kPoseParameterSize);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* pose = parameters[0];
    const Eigen::Map<const Eigen::Quaterniond> R_cam_world(pose);
    const Eigen::Map<const Eigen::Vector3d> t_cam_world(pose + 4);
    const Eigen::Matrix3d rotation = R_cam_world.toRotationMatrix();
    const Eigen::Quaterniond quaternion(R_cam_world);
    double* jacobian = jacobians != nullptr ? jacobians[0] : nullptr;
    for (std::size_t k = 0; k < correspondences_.size(); ++k) {
      const DenseCorrespondence& c = correspondences_[k];
      const Eigen::Vector3d n_cam = rotation * c.n_world;
      const Eigen::Vector3d lever = c.p_cam - t_cam_world;
      residuals[k] = c.sqrt_weight * (n_cam.dot(lever) - c.offset);
      if (jacobian == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, 1, kPoseParameterSize>> row(jacobian +
                                                                   k * kPoseParameterSize);
      row.leftCols<4>() =
          c.sqrt_weight * lever.transpose() * RotatedPointJacobian(quaternion, c.n_world);
      row.rightCols<3>() = -c.sqrt_weight * n_cam.transpose();
    }
    return true;
  }

  std::size_t size() const { return correspondences_.size(); }

 private:
  std::vector<DenseCorrespondence> correspondences_;
};

}  // namespace rgbds::slam

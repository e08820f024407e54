#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include <ceres/sized_cost_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pose_parameterization.h"
#include "rgbds/slam/optim/rgbd_observation.h"

namespace rgbds::slam {

// Reprojection costs of ORB-SLAM's RGB-D edges with analytic Jacobians (autodiff costs several
// times more per residual, and the pose-only problem runs twice per tracked frame).
//
// Residual: sqrt(information) * (observed - projected), with p_cam = R_cam_world * p_world +
// t_cam_world, u = fx x / z + cx, v = fy y / z + cy and, for kResiduals == 3, u_right = u - bf / z.
// Its squared norm is the chi-square compared with kChi2Mono / kChi2Rgbd.
//
// With a disparity information (> 0; the depth noise model's), the third residual is instead
// sqrt(disparity_information) * (observed (u - u_right) - bf / z): the measured depth as a
// disparity, independent of the keypoint's position error, so that a depth camera's precise
// depth weighs as what it is and not like one more pixel coordinate of the keypoint's level.

// Below this |z| the projection is not finite; the evaluation fails (Ceres rejects the step).
constexpr double kMinAbsDepth = 1e-12;

template <int kResiduals>
using MeasurementVector = Eigen::Matrix<double, kResiduals, 1>;

// d(R(q) p) / d(qx, qy, qz, qw) for a unit quaternion q = (v, w), from
// R(q) p = p + 2 w (v x p) + 2 v x (v x p): the derivative in the ambient coordinates of the pose
// block, so that Ceres's manifold maps it onto the tangent space.
inline Eigen::Matrix<double, 3, 4> RotatedPointJacobian(const Eigen::Quaterniond& rotation,
                                                        const Eigen::Vector3d& point) {
  const Eigen::Vector3d v = rotation.vec();
  const double w = rotation.w();
  Eigen::Matrix3d point_cross;
  point_cross << 0.0, -point.z(), point.y(), point.z(), 0.0, -point.x(), -point.y(), point.x(), 0.0;
  Eigen::Matrix<double, 3, 4> jacobian;
  jacobian.leftCols<3>() =
      -2.0 * w * point_cross + 2.0 * (v.dot(point) * Eigen::Matrix3d::Identity() +
                                      v * point.transpose() - 2.0 * point * v.transpose());
  jacobian.col(3) = 2.0 * v.cross(point);
  return jacobian;
}

// The shared residual and Jacobians. `pose` is a PoseParameters block, `p_world_data` 3 doubles;
// each Jacobian (row-major, as Ceres wants) is skipped when null.
template <int kResiduals>
bool EvaluateReprojection(const RgbdIntrinsics& intrinsics,
                          const MeasurementVector<kResiduals>& observed, double sqrt_information,
                          double sqrt_disparity_information, const double* pose,
                          const double* p_world_data, double* residuals, double* jacobian_pose,
                          double* jacobian_point) {
  static_assert(kResiduals == 2 || kResiduals == 3, "mono (u, v) or RGB-D (u, v, u_right)");
  const Eigen::Map<const Eigen::Quaterniond> R_cam_world(pose);
  const Eigen::Map<const Eigen::Vector3d> t_cam_world(pose + 4);
  const Eigen::Map<const Eigen::Vector3d> p_world(p_world_data);
  const Eigen::Matrix3d rotation = R_cam_world.toRotationMatrix();
  const Eigen::Vector3d p_cam = rotation * p_world + t_cam_world;
  if (!(std::abs(p_cam.z()) > kMinAbsDepth)) return false;

  const double inv_z = 1.0 / p_cam.z();
  const double u = intrinsics.fx * p_cam.x() * inv_z + intrinsics.cx;
  const double v = intrinsics.fy * p_cam.y() * inv_z + intrinsics.cy;
  residuals[0] = sqrt_information * (observed[0] - u);
  residuals[1] = sqrt_information * (observed[1] - v);
  if constexpr (kResiduals == 3) {
    if (sqrt_disparity_information > 0.0) {
      residuals[2] =
          sqrt_disparity_information * ((observed[0] - observed[2]) - intrinsics.bf * inv_z);
    } else {
      residuals[2] = sqrt_information * (observed[2] - (u - intrinsics.bf * inv_z));
    }
  }
  if (jacobian_pose == nullptr && jacobian_point == nullptr) return true;

  // d residual / d p_cam.
  const double scaled_inv_z = sqrt_information * inv_z;
  Eigen::Matrix<double, kResiduals, 3> J_residual_cam;
  J_residual_cam(0, 0) = -intrinsics.fx * scaled_inv_z;
  J_residual_cam(0, 1) = 0.0;
  J_residual_cam(0, 2) = intrinsics.fx * p_cam.x() * inv_z * scaled_inv_z;
  J_residual_cam(1, 0) = 0.0;
  J_residual_cam(1, 1) = -intrinsics.fy * scaled_inv_z;
  J_residual_cam(1, 2) = intrinsics.fy * p_cam.y() * inv_z * scaled_inv_z;
  if constexpr (kResiduals == 3) {
    if (sqrt_disparity_information > 0.0) {
      J_residual_cam(2, 0) = 0.0;
      J_residual_cam(2, 1) = 0.0;
      J_residual_cam(2, 2) = sqrt_disparity_information * intrinsics.bf * inv_z * inv_z;
    } else {
      J_residual_cam(2, 0) = -intrinsics.fx * scaled_inv_z;
      J_residual_cam(2, 1) = 0.0;
      J_residual_cam(2, 2) = (intrinsics.fx * p_cam.x() - intrinsics.bf) * inv_z * scaled_inv_z;
    }
  }
  if (jacobian_pose != nullptr) {
    Eigen::Map<Eigen::Matrix<double, kResiduals, kPoseParameterSize, Eigen::RowMajor>> J_pose(
        jacobian_pose);
    J_pose.template leftCols<4>() =
        J_residual_cam * RotatedPointJacobian(Eigen::Quaterniond(R_cam_world), p_world);
    J_pose.template rightCols<3>() = J_residual_cam;
  }
  if (jacobian_point != nullptr) {
    Eigen::Map<Eigen::Matrix<double, kResiduals, 3, Eigen::RowMajor>> J_point(jacobian_point);
    J_point = J_residual_cam * rotation;
  }
  return true;
}

// Pose-only edge: the map point is a constant of the cost, the pose the one parameter block.
template <int kResiduals>
class PoseOnlyReprojectionCost final
    : public ceres::SizedCostFunction<kResiduals, kPoseParameterSize> {
 public:
  // `disparity_information` 0: the third residual is u_right's, weighted by `information`.
  PoseOnlyReprojectionCost(const RgbdIntrinsics& intrinsics, const Eigen::Vector3d& p_world,
                           const MeasurementVector<kResiduals>& observed, double information,
                           double disparity_information = 0.0)
      : intrinsics_(intrinsics),
        p_world_(p_world),
        observed_(observed),
        sqrt_information_(std::sqrt(information)),
        sqrt_disparity_information_(std::sqrt(disparity_information)) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    return EvaluateReprojection<kResiduals>(
        intrinsics_, observed_, sqrt_information_, sqrt_disparity_information_, parameters[0],
        p_world_.data(), residuals, jacobians != nullptr ? jacobians[0] : nullptr, nullptr);
  }

 private:
  RgbdIntrinsics intrinsics_;
  Eigen::Vector3d p_world_;
  MeasurementVector<kResiduals> observed_;
  double sqrt_information_;
  double sqrt_disparity_information_;
};

// Bundle-adjustment edge: parameter blocks (pose, p_world).
template <int kResiduals>
class BundleReprojectionCost final
    : public ceres::SizedCostFunction<kResiduals, kPoseParameterSize, 3> {
 public:
  BundleReprojectionCost(const RgbdIntrinsics& intrinsics,
                         const MeasurementVector<kResiduals>& observed, double information,
                         double disparity_information = 0.0)
      : intrinsics_(intrinsics),
        observed_(observed),
        sqrt_information_(std::sqrt(information)),
        sqrt_disparity_information_(std::sqrt(disparity_information)) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    return EvaluateReprojection<kResiduals>(
        intrinsics_, observed_, sqrt_information_, sqrt_disparity_information_, parameters[0],
        parameters[1], residuals, jacobians != nullptr ? jacobians[0] : nullptr,
        jacobians != nullptr ? jacobians[1] : nullptr);
  }

 private:
  RgbdIntrinsics intrinsics_;
  MeasurementVector<kResiduals> observed_;
  double sqrt_information_;
  double sqrt_disparity_information_;
};

// The cost of one observation: mono without u_right (no depth), RGB-D with it.
inline std::unique_ptr<ceres::CostFunction> MakePoseOnlyCost(
    const RgbdIntrinsics& intrinsics, const Eigen::Vector3d& p_world, const Eigen::Vector2d& pixel,
    const std::optional<double>& u_right, double information, double disparity_information = 0.0) {
  if (!u_right) {
    return std::make_unique<PoseOnlyReprojectionCost<2>>(intrinsics, p_world, pixel, information);
  }
  return std::make_unique<PoseOnlyReprojectionCost<3>>(
      intrinsics, p_world, Eigen::Vector3d(pixel.x(), pixel.y(), *u_right), information,
      disparity_information);
}

inline std::unique_ptr<ceres::CostFunction> MakeBundleCost(const RgbdIntrinsics& intrinsics,
                                                           const Eigen::Vector2d& pixel,
                                                           const std::optional<double>& u_right,
                                                           double information,
                                                           double disparity_information = 0.0) {
  if (!u_right) {
    return std::make_unique<BundleReprojectionCost<2>>(intrinsics, pixel, information);
  }
  return std::make_unique<BundleReprojectionCost<3>>(
      intrinsics, Eigen::Vector3d(pixel.x(), pixel.y(), *u_right), information,
      disparity_information);
}

// The chi-square of one observation at `parameters`: its squared whitened residual, or +inf when
// the projection is not finite (so that it counts as an outlier).
inline double ChiSquare(const ceres::CostFunction& cost, double const* const* parameters) {
  double residuals[3];
  if (!cost.Evaluate(parameters, residuals, nullptr)) {
    return std::numeric_limits<double>::infinity();
  }
  double chi2 = 0.0;
  for (int i = 0; i < cost.num_residuals(); ++i) chi2 += residuals[i] * residuals[i];
  return chi2;
}

inline double ChiSquareThreshold(const ceres::CostFunction& cost) {
  return cost.num_residuals() == 2 ? kChi2Mono : kChi2Rgbd;
}

// Ceres's HuberLoss(delta) applied to a chi-square: the robustified cost is 0.5 * this.
inline double HuberOfChiSquare(double chi2, double delta) {
  return chi2 <= delta * delta ? chi2 : 2.0 * delta * std::sqrt(chi2) - delta * delta;
}

// Depth of p_world in the camera of `pose` (a PoseParameters block).
inline double DepthInCamera(const double* pose, const Eigen::Vector3d& p_world) {
  const Eigen::Map<const Eigen::Quaterniond> R_cam_world(pose);
  return (R_cam_world * p_world).z() + pose[6];
}

}  // namespace rgbds::slam

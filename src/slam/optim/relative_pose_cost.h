#pragma once

#include <cmath>

#include <ceres/sized_cost_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "cost_functions.h"
#include "pose_parameterization.h"
#include "rgbds/core/pose.h"

namespace rgbds::slam {

// The essential-graph edge with analytic Jacobians (autodiff would carry 14-wide jets through
// two quaternion products and a rotation logarithm per edge).
//
// Parameter blocks: the PoseParameters of T_from = T_cam_from_world and T_to = T_cam_to_world.
// Error transform E = T_from_to_measured^-1 * T_from * T_to^-1; residual (6):
//   [ weight * Log(R_E) ; weight * translation_weight * t_E ]
// with Log the rotation vector of R_E and t_E the translation of E as it is (not the V^-1 t of
// the SE(3) logarithm: the two agree to first order at the solution, and t_E keeps the
// translation residual in metres).
//
// The Jacobians are those of the function of the 7 ambient coordinates of each block that the
// formulas below define for any quaternion (R(q) p = p + 2 w (v x p) + 2 v x (v x p), as Eigen
// computes it), so that they equal what autodiff of the same expression gives:
//   q_from_to = q_from * conj(q_to),   q_E = conj(q_M) * q_from_to,
//   t_E = R_M^T (t_from - R(q_from_to) t_to - t_M).

// Quaternion products as matrices on Eigen's coefficient order (x, y, z, w):
// p * q = QuaternionLeftMatrix(p) q = QuaternionRightMatrix(q) p.
inline Eigen::Matrix3d CrossMatrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d cross;
  cross << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return cross;
}

inline Eigen::Matrix4d QuaternionLeftMatrix(const Eigen::Quaterniond& p) {
  Eigen::Matrix4d matrix;
  matrix.topLeftCorner<3, 3>() = p.w() * Eigen::Matrix3d::Identity() + CrossMatrix(p.vec());
  matrix.topRightCorner<3, 1>() = p.vec();
  matrix.bottomLeftCorner<1, 3>() = -p.vec().transpose();
  matrix(3, 3) = p.w();
  return matrix;
}

inline Eigen::Matrix4d QuaternionRightMatrix(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d matrix;
  matrix.topLeftCorner<3, 3>() = q.w() * Eigen::Matrix3d::Identity() - CrossMatrix(q.vec());
  matrix.topRightCorner<3, 1>() = q.vec();
  matrix.bottomLeftCorner<1, 3>() = -q.vec().transpose();
  matrix(3, 3) = q.w();
  return matrix;
}

// Below this |v| (|v| ~ half the angle) the logarithm and its derivative use their series: the
// closed forms lose digits to cancellation there, the series' truncation is O(|v|^4) relative.
constexpr double kSmallQuaternionVector = 1e-3;

// The rotation vector of the (not necessarily unit) quaternion q = (v, w): 2 atan2(|v|, w) v / |v|
// on the hemisphere w >= 0 (q and -q are the same rotation), and, when `jacobian` is not null,
// its derivative with respect to (x, y, z, w).
inline Eigen::Vector3d QuaternionLog(const Eigen::Quaterniond& q,
                                     Eigen::Matrix<double, 3, 4>* jacobian) {
  const double sign = q.w() < 0.0 ? -1.0 : 1.0;
  const Eigen::Vector3d v = sign * q.vec();
  const double w = sign * q.w();
  const double norm_squared = v.squaredNorm();
  const double norm = std::sqrt(norm_squared);
  // log = f(|v|, w) v, f = 2 atan2(|v|, w) / |v|; g = (df / d|v|) / |v|.
  double f;
  double g;
  if (norm < kSmallQuaternionVector) {
    const double w2 = w * w;
    const double w3 = w2 * w;
    f = 2.0 / w - 2.0 * norm_squared / (3.0 * w3);
    g = -4.0 / (3.0 * w3) + 8.0 * norm_squared / (5.0 * w3 * w2);
  } else {
    const double angle = std::atan2(norm, w);
    f = 2.0 * angle / norm;
    g = 2.0 * (w * norm / (norm_squared + w * w) - angle) / (norm_squared * norm);
  }
  if (jacobian != nullptr) {
    const double df_dw = -2.0 / (norm_squared + w * w);
    // d log / d(sign q) then times sign: the flip is part of the function.
    jacobian->leftCols<3>() = sign * (f * Eigen::Matrix3d::Identity() + g * v * v.transpose());
    jacobian->col(3) = sign * df_dw * v;
  }
  return f * v;
}

class RelativePoseCost final
    : public ceres::SizedCostFunction<6, kPoseParameterSize, kPoseParameterSize> {
 public:
  RelativePoseCost(const Pose& T_from_to, double weight, double translation_weight)
      : q_measured_inverse_(Eigen::Quaterniond(T_from_to.linear()).conjugate()),
        R_measured_transpose_(T_from_to.linear().transpose()),
        t_measured_(T_from_to.translation()),
        rotation_scale_(weight),
        translation_scale_(weight * translation_weight) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Quaterniond> q_from(parameters[0]);
    const Eigen::Map<const Eigen::Vector3d> t_from(parameters[0] + 4);
    const Eigen::Map<const Eigen::Quaterniond> q_to(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> t_to(parameters[1] + 4);

    const Eigen::Quaterniond q_from_to = q_from * q_to.conjugate();
    const Eigen::Quaterniond q_error = q_measured_inverse_ * q_from_to;
    const Eigen::Vector3d t_error =
        R_measured_transpose_ * (t_from - q_from_to * t_to - t_measured_);

    const bool want_from = jacobians != nullptr && jacobians[0] != nullptr;
    const bool want_to = jacobians != nullptr && jacobians[1] != nullptr;
    Eigen::Matrix<double, 3, 4> J_log;
    Eigen::Map<Eigen::Matrix<double, 6, 1>> residual(residuals);
    residual.head<3>() =
        rotation_scale_ * QuaternionLog(q_error, want_from || want_to ? &J_log : nullptr);
    residual.tail<3>() = translation_scale_ * t_error;
    if (!want_from && !want_to) return true;

    // d residual / d q_from_to, rotation rows (through q_error) and translation rows.
    Eigen::Matrix<double, 6, 4> J_q_from_to;
    J_q_from_to.topRows<3>() = rotation_scale_ * J_log * QuaternionLeftMatrix(q_measured_inverse_);
    J_q_from_to.bottomRows<3>() =
        -translation_scale_ * R_measured_transpose_ * RotatedPointJacobian(q_from_to, t_to);

    using BlockJacobian = Eigen::Matrix<double, 6, kPoseParameterSize, Eigen::RowMajor>;
    if (want_from) {
      Eigen::Map<BlockJacobian> J_from(jacobians[0]);
      J_from.leftCols<4>() = J_q_from_to * QuaternionRightMatrix(q_to.conjugate());
      J_from.topRightCorner<3, 3>().setZero();
      J_from.bottomRightCorner<3, 3>() = translation_scale_ * R_measured_transpose_;
    }
    if (want_to) {
      // conj(q_to) flips the sign of the vector part.
      Eigen::Matrix4d J_q_from_to_q_to = QuaternionLeftMatrix(q_from);
      J_q_from_to_q_to.leftCols<3>() *= -1.0;
      Eigen::Map<BlockJacobian> J_to(jacobians[1]);
      J_to.leftCols<4>() = J_q_from_to * J_q_from_to_q_to;
      J_to.topRightCorner<3, 3>().setZero();
      J_to.bottomRightCorner<3, 3>() =
          -translation_scale_ * R_measured_transpose_ * q_from_to.toRotationMatrix();
    }
    return true;
  }

 private:
  Eigen::Quaterniond q_measured_inverse_;
  Eigen::Matrix3d R_measured_transpose_;
  Eigen::Vector3d t_measured_;
  double rotation_scale_;
  double translation_scale_;
};

}  // namespace rgbds::slam

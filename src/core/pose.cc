#include "rgbds/core/pose.h"

#include <algorithm>
#include <limits>

#include <Eigen/SVD>

namespace rgbds {

Pose MakePose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  Pose pose = Pose::Identity();
  pose.linear() = rotation;
  pose.translation() = translation;
  return pose;
}

Pose MakePose(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation) {
  return MakePose(rotation.normalized().toRotationMatrix(), translation);
}

double RigidTransformError(const Eigen::Matrix4d& matrix) {
  if (!matrix.allFinite()) return std::numeric_limits<double>::infinity();
  const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
  if (!(rotation.determinant() > 0.0)) return std::numeric_limits<double>::infinity();
  const double last_row_error =
      (matrix.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  const double orthonormality_error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return std::max(last_row_error, orthonormality_error);
}

bool IsValidRigidTransform(const Eigen::Matrix4d& matrix, double tolerance) {
  return RigidTransformError(matrix) <= tolerance;
}

Pose Renormalised(const Pose& pose) {
  return MakePose(Eigen::Quaterniond(pose.linear()), pose.translation());
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& matrix) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(matrix, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  correction(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * correction * svd.matrixV().transpose();
}

}  // namespace rgbds

#include "rgbds/eval/trajectory_alignment.h"

#include <cmath>

#include <Eigen/SVD>

#include "rgbds/core/error.h"

namespace rgbds {

std::string AlignmentName(AlignmentKind kind) {
  switch (kind) {
    case AlignmentKind::kSE3:
      return "se3";
    case AlignmentKind::kSim3:
      return "sim3";
    case AlignmentKind::kNone:
      return "none";
  }
  return "unknown";
}

AlignmentKind ParseAlignmentKind(const std::string& name) {
  for (AlignmentKind kind : {AlignmentKind::kSE3, AlignmentKind::kSim3, AlignmentKind::kNone}) {
    if (name == AlignmentName(kind)) return kind;
  }
  ThrowError("trajectory alignment '{}' is unknown, expected se3, sim3 or none", name);
}

Eigen::Vector3d TrajectoryAlignment::Apply(const Eigen::Vector3d& p_estimate) const {
  return T_reference_estimate * (scale * p_estimate);
}

Pose TrajectoryAlignment::Apply(const Pose& T_world_cam) const {
  return MakePose(Eigen::Matrix3d(T_reference_estimate.rotation() * T_world_cam.rotation()),
                  Apply(Eigen::Vector3d(T_world_cam.translation())));
}

TrajectoryAlignment AlignPositions(const Eigen::Matrix3Xd& estimated_positions,
                                   const Eigen::Matrix3Xd& reference_positions,
                                   AlignmentKind kind) {
  RGBDS_CHECK(estimated_positions.cols() == reference_positions.cols(),
              "cannot align {} estimated positions with {} reference positions, expected "
              "corresponding (equally many) positions",
              estimated_positions.cols(), reference_positions.cols());
  TrajectoryAlignment alignment;
  alignment.kind = kind;
  if (kind == AlignmentKind::kNone) return alignment;
  const Eigen::Index count = estimated_positions.cols();
  RGBDS_CHECK(count >= 3, "{} alignment needs at least 3 corresponding positions, got {}",
              AlignmentName(kind), count);

  const Eigen::Vector3d estimated_mean = estimated_positions.rowwise().mean();
  const Eigen::Vector3d reference_mean = reference_positions.rowwise().mean();
  const Eigen::Matrix3Xd estimated_centred = estimated_positions.colwise() - estimated_mean;
  const Eigen::Matrix3Xd reference_centred = reference_positions.colwise() - reference_mean;
  const double n = static_cast<double>(count);
  // Cross-covariance reference x estimate; its SVD gives the rotation (Umeyama, eq. 38-40).
  const Eigen::Matrix3d covariance = reference_centred * estimated_centred.transpose() / n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d signs = Eigen::Vector3d::Ones();
  // U * V^T would be a reflection: flip the direction of least covariance instead.
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) signs.z() = -1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();

  if (kind == AlignmentKind::kSim3) {
    const double estimated_variance = estimated_centred.squaredNorm() / n;
    RGBDS_CHECK(estimated_variance > 0.0,
                "Sim(3) alignment: all {} estimated positions coincide, so no scale is defined "
                "(did tracking fail?)",
                count);
    alignment.scale = svd.singularValues().dot(signs) / estimated_variance;
    RGBDS_CHECK(std::isfinite(alignment.scale) && alignment.scale > 0.0,
                "Sim(3) alignment: scale {} is not a positive number (degenerate positions)",
                alignment.scale);
  }
  alignment.T_reference_estimate =
      MakePose(rotation, reference_mean - alignment.scale * rotation * estimated_mean);
  return alignment;
}

}  // namespace rgbds

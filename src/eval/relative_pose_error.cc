#include "rgbds/eval/relative_pose_error.h"

#include <cmath>

#include <Eigen/Geometry>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;

using PosePairs = std::vector<std::pair<std::size_t, std::size_t>>;

PosePairs PairsByFrames(std::size_t count, std::size_t step, bool all_pairs) {
  PosePairs pairs;
  for (std::size_t i = 0; i + step < count; i += all_pairs ? 1 : step) {
    pairs.emplace_back(i, i + step);
  }
  return pairs;
}

PosePairs PairsByPath(const std::vector<Eigen::Vector3d>& positions, double path_length,
                      bool all_pairs) {
  PosePairs pairs;
  std::vector<double> steps;  // steps[k]: path from pose k to pose k + 1
  for (std::size_t k = 1; k < positions.size(); ++k) {
    steps.push_back((positions[k] - positions[k - 1]).norm());
  }
  if (!all_pairs) {
    std::vector<std::size_t> anchors;
    double path = 0.0;
    for (std::size_t k = 1; k < positions.size(); ++k) {
      path += steps[k - 1];
      if (path >= path_length) {
        anchors.push_back(k);
        path = 0.0;
      }
    }
    for (std::size_t a = 1; a < anchors.size(); ++a) pairs.emplace_back(anchors[a - 1], anchors[a]);
    return pairs;
  }
  for (std::size_t i = 0; i < positions.size(); ++i) {
    double path = 0.0;
    std::size_t j = i + 1;
    for (; j < positions.size(); ++j) {
      path += steps[j - 1];
      if (path >= path_length) break;
    }
    // The path from a later start is no longer (also in floating point: the partial sums only
    // drop a non-negative first term), so no later start can reach the length either.
    if (j == positions.size()) break;
    pairs.emplace_back(i, j);
  }
  return pairs;
}

}  // namespace

void RelativePoseErrorOptions::Check() const {
  if (delta_unit == RelativePoseDeltaUnit::kFrames) {
    RGBDS_CHECK(std::isfinite(delta) && delta >= 1.0 && delta == std::floor(delta),
                "RPE delta {} (frames) is not a whole number >= 1 of poses", delta);
  } else {
    RGBDS_CHECK(std::isfinite(delta) && delta > 0.0,
                "RPE delta {} (metres) is not a positive path length", delta);
  }
}

std::vector<std::pair<std::size_t, std::size_t>> SelectRelativePosePairs(
    const std::vector<Eigen::Vector3d>& reference_positions,
    const RelativePoseErrorOptions& options) {
  options.Check();
  if (options.delta_unit == RelativePoseDeltaUnit::kFrames) {
    return PairsByFrames(reference_positions.size(), static_cast<std::size_t>(options.delta),
                         options.all_pairs);
  }
  return PairsByPath(reference_positions, options.delta, options.all_pairs);
}

double RotationAngleDegrees(const Eigen::Matrix3d& rotation) {
  const Eigen::Quaterniond quaternion(rotation);
  const double radians = 2.0 * std::atan2(quaternion.vec().norm(), std::abs(quaternion.w()));
  return radians * kDegreesPerRadian;
}

RelativePoseError ComputeRelativePoseError(const Trajectory& estimate, const Trajectory& reference,
                                           const Association& association,
                                           const RelativePoseErrorOptions& options) {
  std::vector<Eigen::Vector3d> reference_positions;
  reference_positions.reserve(association.size());
  for (const auto& [estimate_index, reference_index] : association) {
    reference_positions.push_back(reference.at(reference_index).T_world_cam.translation());
  }
  RelativePoseError rpe;
  rpe.options = options;
  rpe.pairs = SelectRelativePosePairs(reference_positions, options);
  for (const auto& [i, j] : rpe.pairs) {
    const Pose& P_i = estimate.at(association[i].first).T_world_cam;
    const Pose& P_j = estimate.at(association[j].first).T_world_cam;
    const Pose& Q_i = reference.at(association[i].second).T_world_cam;
    const Pose& Q_j = reference.at(association[j].second).T_world_cam;
    const Pose T_cami_camj_reference = Q_i.inverse() * Q_j;
    const Pose T_cami_camj_estimate = P_i.inverse() * P_j;
    const Pose error = T_cami_camj_reference.inverse() * T_cami_camj_estimate;
    rpe.translation_errors.push_back(error.translation().norm());
    rpe.rotation_errors_deg.push_back(RotationAngleDegrees(error.linear()));
  }
  rpe.translation = ComputeStatistics(rpe.translation_errors);
  rpe.rotation_deg = ComputeStatistics(rpe.rotation_errors_deg);
  return rpe;
}

}  // namespace rgbds

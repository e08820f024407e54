#include "rgbds/eval/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Geometry>

#include "rgbds/core/error.h"
#include "rgbds/io/association.h"

namespace rgbds {

Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 double max_difference) {
  // AssociateTimestamps wants sorted lists; trajectories are matched through their sort order so
  // that the result indexes the caller's trajectories.
  const auto sorted_order = [](const Trajectory& trajectory) {
    std::vector<std::size_t> order(trajectory.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return trajectory[a].timestamp < trajectory[b].timestamp;
    });
    return order;
  };
  const auto timestamps_in = [](const Trajectory& trajectory,
                                const std::vector<std::size_t>& order) {
    std::vector<double> timestamps(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) timestamps[k] = trajectory[order[k]].timestamp;
    return timestamps;
  };
  const std::vector<std::size_t> estimate_order = sorted_order(estimate);
  const std::vector<std::size_t> truth_order = sorted_order(ground_truth);
  Association association;
  for (const auto& [i, j] :
       AssociateTimestamps(timestamps_in(estimate, estimate_order),
                           timestamps_in(ground_truth, truth_order), max_difference)) {
    association.emplace_back(estimate_order[i], truth_order[j]);
  }
  std::sort(association.begin(), association.end());
  return association;
}

ErrorStatistics ComputeStatistics(std::vector<double> errors) {
  ErrorStatistics stats;
  stats.count = errors.size();
  if (errors.empty()) return stats;
  double sum = 0.0;
  double sum_squares = 0.0;
  for (double e : errors) {
    sum += e;
    sum_squares += e * e;
  }
  const double n = static_cast<double>(errors.size());
  stats.mean = sum / n;
  stats.rmse = std::sqrt(sum_squares / n);
  double variance = 0.0;
  for (double e : errors) variance += (e - stats.mean) * (e - stats.mean);
  stats.std = std::sqrt(variance / n);
  std::sort(errors.begin(), errors.end());
  stats.min = errors.front();
  stats.max = errors.back();
  const std::size_t mid = errors.size() / 2;
  stats.median = errors.size() % 2 == 1 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return stats;
}

void ValidateTrajectory(const Trajectory& trajectory, const std::string& source) {
  RGBDS_CHECK(!trajectory.empty(), "{}: the trajectory has no poses", source);
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const StampedPose& pose = trajectory[i];
    RGBDS_CHECK(std::isfinite(pose.timestamp),
                "{}: pose {} has timestamp {}, expected a finite time", source, i, pose.timestamp);
    const Eigen::Vector3d translation = pose.T_world_cam.translation();
    RGBDS_CHECK(translation.allFinite(),
                "{}: pose {} (timestamp {:.6f}) has position ({} {} {}), expected finite values",
                source, i, pose.timestamp, translation.x(), translation.y(), translation.z());
    const Eigen::Matrix3d rotation = pose.T_world_cam.linear();
    RGBDS_CHECK(rotation.allFinite(),
                "{}: pose {} (timestamp {:.6f}) has a rotation with non-finite entries", source, i,
                pose.timestamp);
    const double orthonormality_error =
        (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    RGBDS_CHECK(orthonormality_error <= 1e-6 && rotation.determinant() > 0.0,
                "{}: pose {} (timestamp {:.6f}) has a rotation block with |R^T R - I| = {:.3g} "
                "and det R = {:.6g}, expected an orthonormal matrix with determinant +1 (to 1e-6)",
                source, i, pose.timestamp, orthonormality_error, rotation.determinant());
    if (i > 0 && !(pose.timestamp > trajectory[i - 1].timestamp)) {
      ThrowError(
          "{}: pose {} has timestamp {:.6f}, {} pose {} ({:.6f}), expected strictly increasing "
          "timestamps (a trajectory file is written in time order; repeated or out-of-order poses "
          "mean concatenated runs or a corrupt file)",
          source, i, pose.timestamp,
          pose.timestamp == trajectory[i - 1].timestamp ? "the same as" : "before", i - 1,
          trajectory[i - 1].timestamp);
    }
  }
}

AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(const Trajectory& estimate,
                                                       const Trajectory& ground_truth,
                                                       const Association& association,
                                                       AlignmentKind alignment) {
  const std::size_t minimum = alignment == AlignmentKind::kNone ? 1 : 3;
  RGBDS_CHECK(association.size() >= minimum,
              "only {} of {} estimated poses are associated by timestamp with the {} reference "
              "poses, expected at least {} for {} alignment: check that both trajectories use the "
              "same clock and time origin (a time offset?) and the association limit "
              "(Eval.maxTimeDifference)",
              association.size(), estimate.size(), ground_truth.size(), minimum,
              AlignmentName(alignment));
  Eigen::Matrix3Xd estimated_positions(3, association.size());
  Eigen::Matrix3Xd reference_positions(3, association.size());
  for (std::size_t k = 0; k < association.size(); ++k) {
    estimated_positions.col(k) = estimate[association[k].first].T_world_cam.translation();
    reference_positions.col(k) = ground_truth[association[k].second].T_world_cam.translation();
  }
  AbsoluteTrajectoryError ate;
  ate.associated = association.size();
  ate.alignment = AlignPositions(estimated_positions, reference_positions, alignment);
  ate.errors.resize(association.size());
  for (std::size_t k = 0; k < association.size(); ++k) {
    ate.errors[k] = (ate.alignment.Apply(Eigen::Vector3d(estimated_positions.col(k))) -
                     reference_positions.col(k))
                        .norm();
  }
  ate.translation = ComputeStatistics(ate.errors);
  return ate;
}

}  // namespace rgbds

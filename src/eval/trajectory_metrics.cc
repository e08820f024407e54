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

AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(const Trajectory& estimate,
                                                       const Trajectory& ground_truth,
                                                       const Association& association) {
  RGBDS_CHECK(association.size() >= 3,
              "only {} poses could be associated by timestamp, expected at least 3 for alignment "
              "(check that both trajectories use the same clock)",
              association.size());
  Eigen::Matrix3Xd estimated_positions(3, association.size());
  Eigen::Matrix3Xd true_positions(3, association.size());
  for (std::size_t k = 0; k < association.size(); ++k) {
    estimated_positions.col(k) = estimate[association[k].first].T_world_cam.translation();
    true_positions.col(k) = ground_truth[association[k].second].T_world_cam.translation();
  }
  AbsoluteTrajectoryError ate;
  ate.associated = association.size();
  // Eigen's Umeyama solves the same least-squares problem as Horn's closed form used by TUM's
  // evaluate_ate.py, with the determinant correction that rules out reflections.
  ate.T_groundtruth_estimate.matrix() =
      Eigen::umeyama(estimated_positions, true_positions, /*with_scaling=*/false);
  ate.errors.resize(association.size());
  for (std::size_t k = 0; k < association.size(); ++k) {
    ate.errors[k] =
        (ate.T_groundtruth_estimate * estimated_positions.col(k) - true_positions.col(k)).norm();
  }
  ate.translation = ComputeStatistics(ate.errors);
  return ate;
}

}  // namespace rgbds

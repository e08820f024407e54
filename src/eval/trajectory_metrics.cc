#include "rgbds/eval/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include <Eigen/Geometry>

#include "rgbds/core/error.h"

namespace rgbds {

Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 double max_difference) {
  // Ground-truth timestamps sorted once so that each estimate only visits its window.
  std::vector<std::size_t> gt_order(ground_truth.size());
  std::iota(gt_order.begin(), gt_order.end(), 0);
  std::sort(gt_order.begin(), gt_order.end(), [&](std::size_t a, std::size_t b) {
    return ground_truth[a].timestamp < ground_truth[b].timestamp;
  });
  std::vector<double> gt_times(gt_order.size());
  for (std::size_t k = 0; k < gt_order.size(); ++k)
    gt_times[k] = ground_truth[gt_order[k]].timestamp;

  std::vector<std::tuple<double, std::size_t, std::size_t>> candidates;
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    const double t = estimate[i].timestamp;
    auto first = std::lower_bound(gt_times.begin(), gt_times.end(), t - max_difference);
    for (auto it = first; it != gt_times.end() && *it <= t + max_difference; ++it) {
      const double difference = std::abs(*it - t);
      if (difference < max_difference) {
        candidates.emplace_back(difference, i, gt_order[it - gt_times.begin()]);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> estimate_used(estimate.size(), false);
  std::vector<bool> gt_used(ground_truth.size(), false);
  Association association;
  for (const auto& [difference, i, j] : candidates) {
    if (estimate_used[i] || gt_used[j]) continue;
    estimate_used[i] = gt_used[j] = true;
    association.emplace_back(i, j);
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

#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "rgbds/io/trajectory_io.h"

namespace rgbds {

// Index pairs (estimate, ground truth) matched by timestamp.
using Association = std::vector<std::pair<std::size_t, std::size_t>>;

// TUM's associate.py rule (AssociateTimestamps of rgbds/io/association.h) on trajectories in any
// order: closest unique pairs with |t_a - t_b| < max_difference. Sorted by estimate index.
Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 double max_difference = 0.02);

// Summary statistics of a set of errors (metres), as TUM's evaluate_ate.py prints them; `std` is
// the population standard deviation (numpy's default).
struct ErrorStatistics {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
};

ErrorStatistics ComputeStatistics(std::vector<double> errors);

struct AbsoluteTrajectoryError {
  ErrorStatistics translation;  // metres, after alignment
  Pose T_groundtruth_estimate;  // the alignment applied to the estimate
  std::size_t associated = 0;   // number of matched poses
  std::vector<double> errors;   // per associated pose, in association order
};

// ATE: rigid (SE(3), no scale) least-squares alignment of the estimated positions onto the
// ground-truth positions (Umeyama / Horn, reflection-safe), then the translational error of each
// associated pose. Throws rgbds::Error when fewer than 3 poses are associated.
AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(const Trajectory& estimate,
                                                       const Trajectory& ground_truth,
                                                       const Association& association);

}  // namespace rgbds

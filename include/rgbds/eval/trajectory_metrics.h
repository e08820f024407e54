#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "rgbds/eval/trajectory_alignment.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds {

// Index pairs (estimate, ground truth) matched by timestamp.
using Association = std::vector<std::pair<std::size_t, std::size_t>>;

// TUM's associate.py rule (AssociateTimestamps of rgbds/io/association.h) on trajectories in any
// order: closest unique pairs with |t_a - t_b| < max_difference. Sorted by estimate index.
// evo associates differently: each pose of the shorter trajectory with its nearest pose of the
// longer one, |dt| <= --t_max_diff (default 0.01 s), a pose possibly used twice. Both give the
// same pairs when every nearest pose is distinct and within the limit, as for a 30 Hz estimate
// against TUM's 100 Hz ground truth: compare with evo run with --t_max_diff 0.02.
Association AssociateByTimestamp(const Trajectory& estimate, const Trajectory& ground_truth,
                                 double max_difference = 0.02);

// Throws rgbds::Error unless `trajectory` is what the metrics assume: at least one pose, finite
// timestamps and poses, rotations orthonormal with determinant +1 (to 1e-6), and strictly
// increasing timestamps. The message names `source` (the file, or what the trajectory is), the
// pose index (0-based, counting poses, not file lines) and its timestamp.
// Unsorted or repeated timestamps are errors rather than sorted away: SLAM systems write poses in
// time order, so an out-of-order or repeated pose means concatenated runs or a corrupt file, and
// the frame-delta RPE pairs follow that order.
void ValidateTrajectory(const Trajectory& trajectory, const std::string& source);

// Summary statistics of a set of errors, as TUM's evaluate_ate.py and evo print them; `std` is
// the population standard deviation (numpy's default), `median` the mean of the two middle values
// for an even count (numpy.median). All zero for no errors.
struct ErrorStatistics {
  std::size_t count = 0;
  double rmse = 0.0;  // sqrt(mean(e^2))
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
};

ErrorStatistics ComputeStatistics(std::vector<double> errors);

// Absolute trajectory error, translation part: for associated pose k,
//   e_k = |Apply(alignment, p_estimate_k) - p_reference_k|   (metres),
// the alignment fitted to the associated positions by least squares (AlignPositions). With kSE3
// this is TUM's evaluate_ate.py ("absolute_translational_error") and `evo_ape tum ref est -a`;
// with kSim3 `evo_ape ... -as`; with kNone `evo_ape` without -a. `translation.rmse` is the
// number papers report as "ATE RMSE". SplaTAM and SGS-SLAM print "ATE RMSE" but compute the mean
// of e_k: compare their numbers with `translation.mean`.
struct AbsoluteTrajectoryError {
  ErrorStatistics translation;    // of `errors`, metres
  TrajectoryAlignment alignment;  // applied to the estimate (kind, scale, T_reference_estimate)
  std::size_t associated = 0;     // number of associated poses
  std::vector<double> errors;     // e_k per associated pose, in association order, metres
};

// ATE over `association` (pairs of indices into estimate and ground_truth). Throws rgbds::Error
// when fewer poses are associated than the alignment needs (3 for kSE3 / kSim3, 1 for kNone); the
// message gives the counts and time spans of both trajectories and suggests what to check.
AbsoluteTrajectoryError ComputeAbsoluteTrajectoryError(
    const Trajectory& estimate, const Trajectory& ground_truth, const Association& association,
    AlignmentKind alignment = AlignmentKind::kSE3);

}  // namespace rgbds

#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "rgbds/eval/trajectory_metrics.h"

namespace rgbds {

// Relative pose error as evo's `evo_rpe` defines it (the TUM RGB-D benchmark's RPE). Over the
// associated sequence (k-th associated pose: estimate P_k, reference Q_k, both T_world_cam), each
// selected pair (i, j), i < j, gives the error transform
//   E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j),
// its translation error |t(E)| in metres (evo's translation_part, its default) and its rotation
// error angle(R(E)) in degrees (evo's rotation_angle_deg), angle in [0, 180]. A transform applied
// to all poses of one trajectory from the left (a global rigid motion) cancels, so RPE needs no
// alignment; a scale does not cancel (see EvaluateTrajectory for Sim(3)).
//
// Pair selection ("pairs" below are positions in the association, not trajectory indices):
//   kFrames, consecutive (evo's default, --delta_unit f): (0, d), (d, 2d), (2d, 3d), ...
//   kFrames, all_pairs (evo --all_pairs): (i, i + d) for every i.
//   kMetres, consecutive (evo --delta_unit m --pairs_from_reference, all_pairs off): walking the
//     reference positions from the first associated pose, the path length |Q_k+1 - Q_k| is summed
//     and a pose becomes an anchor when the sum reaches d (>= d), which restarts the sum at 0;
//     pairs join consecutive anchors. As in evo, the first anchor is the first pose d metres of
//     path after pose 0, not pose 0 itself, so the path before it is not evaluated. Without
//     --pairs_from_reference evo measures the path on the estimate instead; the reference is used
//     here so that the pairs do not depend on the estimate being judged.
//   kMetres, all_pairs: for every i, (i, j) with j the first pose whose reference path length
//     from i is >= d; poses with no such j are skipped. evo's --all_pairs instead picks the j
//     whose path is nearest to d within +-10% (--delta_tol): not the same pairs.
// The path is that of the associated reference poses (as evo after its timestamp association),
// not of every ground-truth pose.
enum class RelativePoseDeltaUnit {
  kFrames,  // a number of associated poses
  kMetres,  // a length of reference path
};

struct RelativePoseErrorOptions {
  // Unit of `delta`.
  RelativePoseDeltaUnit delta_unit = RelativePoseDeltaUnit::kFrames;
  // Pair spacing: a whole number >= 1 of poses for kFrames (evo's default 1), a path length in
  // metres > 0 for kMetres.
  double delta = 1.0;
  // false: consecutive, non-overlapping pairs (evo's default); true: a pair from every pose.
  bool all_pairs = false;

  // Throws rgbds::Error naming the field for a delta that is not as above.
  void Check() const;
};

struct RelativePoseError {
  RelativePoseErrorOptions options;  // how the pairs were chosen
  // (i, j) positions in the association, in order of i.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::vector<double> translation_errors;   // |t(E)| per pair, metres
  std::vector<double> rotation_errors_deg;  // angle(R(E)) per pair, degrees
  ErrorStatistics translation;              // of translation_errors, metres
  ErrorStatistics rotation_deg;             // of rotation_errors_deg, degrees
};

// The pairs `options` selects over `reference_positions` (the associated reference positions in
// order; only their count matters for kFrames). Empty when the sequence is too short.
std::vector<std::pair<std::size_t, std::size_t>> SelectRelativePosePairs(
    const std::vector<Eigen::Vector3d>& reference_positions,
    const RelativePoseErrorOptions& options);

// RPE of `estimate` against `reference` over `association` (pairs of indices into them, in time
// order as AssociateByTimestamp returns them for sorted trajectories). No pairs (a sequence too
// short for the delta) gives empty errors and zero statistics, not an error.
RelativePoseError ComputeRelativePoseError(const Trajectory& estimate, const Trajectory& reference,
                                           const Association& association,
                                           const RelativePoseErrorOptions& options = {});

// The rotation angle of R in degrees, in [0, 180], accurate for small angles (from the quaternion,
// 2 atan2(|v|, |w|), rather than acos of the trace).
double RotationAngleDegrees(const Eigen::Matrix3d& rotation);

}  // namespace rgbds

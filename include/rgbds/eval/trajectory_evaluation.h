#pragma once

#include <cstddef>
#include <string>

#include "rgbds/eval/relative_pose_error.h"
#include "rgbds/eval/trajectory_alignment.h"
#include "rgbds/eval/trajectory_metrics.h"

namespace rgbds {

// Everything `rgbds_slam eval` reports about a trajectory, in one call. The steps, and the tools
// whose numbers they reproduce (to 1e-6 m on the same files and the same associated poses):
//   1. ValidateTrajectory on both (finite, rigid, strictly increasing timestamps).
//   2. AssociateByTimestamp (TUM associate.py, |dt| < max_time_difference).
//   3. ATE after `alignment` (ComputeAbsoluteTrajectoryError): kSE3 = evaluate_ate.py and
//      `evo_ape tum ref est -a`; kSim3 = `evo_ape ... -as`; kNone = `evo_ape` without -a.
//   4. RPE (ComputeRelativePoseError) with a frame delta (`evo_rpe tum ref est --delta N`) and a
//      distance delta (`evo_rpe ... --delta D --delta_unit m --pairs_from_reference`), both with
//      consecutive pairs unless rpe_all_pairs (`--all_pairs`; see relative_pose_error.h for how
//      the distance pairs then differ from evo's). For kSim3 the estimate's positions are first
//      multiplied by the fitted scale, as `evo_rpe -as` does (the rigid part of an alignment
//      cancels in RPE); for kSE3 and kNone the estimate is used as given.
struct TrajectoryEvaluationOptions {
  // Association limit in seconds: poses pair up when |t_estimate - t_reference| < this (TUM's
  // default 0.02; Eval.maxTimeDifference).
  double max_time_difference = 0.02;
  // Alignment before ATE; kSim3 also rescales the estimate for RPE.
  AlignmentKind alignment = AlignmentKind::kSE3;
  // Frame-delta RPE spacing in associated poses (evo's default 1); 0 = no frame-delta RPE.
  std::size_t rpe_frame_delta = 1;
  // Distance-delta RPE spacing in metres of reference path; 0 = no distance-delta RPE. 0.1 m is
  // a few frames of hand-held motion (fr1 moves ~0.4 m/s), so short drift is measured on the
  // same length of motion whatever the frame rate or speed of a sequence.
  double rpe_distance_delta = 0.1;
  // Pairs from every pose instead of consecutive, non-overlapping pairs (evo's default).
  bool rpe_all_pairs = false;
  // How error messages name the two trajectories (e.g. their files).
  std::string estimate_name = "estimated trajectory";
  std::string reference_name = "reference trajectory";

  // Throws rgbds::Error naming the field for a value out of range.
  void Check() const;
};

struct TrajectoryEvaluation {
  TrajectoryEvaluationOptions options;  // as given
  std::size_t estimated_poses = 0;      // poses in the estimate
  std::size_t reference_poses = 0;      // poses in the reference
  std::size_t associated_poses = 0;     // associated pairs (= ate.associated)
  // (estimate index, reference index) pairs, in time order.
  Association association;
  // ate.translation: ATE statistics in metres (rmse is "ATE RMSE"; SplaTAM / SGS-SLAM's "ATE
  // RMSE" is ate.translation.mean); ate.alignment: kind, scale (1 unless kSim3) and
  // T_reference_estimate; ate.errors: per associated pose.
  AbsoluteTrajectoryError ate;
  // Translation (m) and rotation (deg) RPE with the frame delta; no pairs when it is off or the
  // sequence is shorter than the delta.
  RelativePoseError rpe_frame;
  // The same with the distance delta (rpe_distance.options.delta in metres).
  RelativePoseError rpe_distance;
};

// Evaluates `estimate` against `reference` (both T_world_cam; for a dataset use
// Dataset::ReferenceTrajectory()). Throws rgbds::Error for invalid options, an invalid trajectory
// (naming it) and too few associated poses for the alignment (with counts, time spans and what to
// check).
TrajectoryEvaluation EvaluateTrajectory(const Trajectory& estimate, const Trajectory& reference,
                                        const TrajectoryEvaluationOptions& options = {});

}  // namespace rgbds

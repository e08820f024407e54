#include "rgbds/eval/trajectory_evaluation.h"

#include <cmath>

#include <fmt/format.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

std::string TimeSpan(const Trajectory& trajectory) {
  return fmt::format("{} poses, {:.6f} .. {:.6f} s", trajectory.size(),
                     trajectory.front().timestamp, trajectory.back().timestamp);
}

RelativePoseError RelativePoseErrorBy(const Trajectory& estimate, const Trajectory& reference,
                                      const Association& association, RelativePoseDeltaUnit unit,
                                      double delta, bool all_pairs) {
  RelativePoseErrorOptions options;
  options.delta_unit = unit;
  options.delta = delta;
  options.all_pairs = all_pairs;
  if (delta == 0.0) {
    RelativePoseError off;
    off.options = options;
    return off;
  }
  return ComputeRelativePoseError(estimate, reference, association, options);
}

}  // namespace

void TrajectoryEvaluationOptions::Check() const {
  RGBDS_CHECK(std::isfinite(max_time_difference) && max_time_difference > 0.0,
              "trajectory evaluation: max_time_difference {} s is not a positive time",
              max_time_difference);
  RGBDS_CHECK(std::isfinite(rpe_distance_delta) && rpe_distance_delta >= 0.0,
              "trajectory evaluation: rpe_distance_delta {} m is not a path length >= 0 (0 = off)",
              rpe_distance_delta);
}

TrajectoryEvaluation EvaluateTrajectory(const Trajectory& estimate, const Trajectory& reference,
                                        const TrajectoryEvaluationOptions& options) {
  options.Check();
  ValidateTrajectory(estimate, options.estimate_name);
  ValidateTrajectory(reference, options.reference_name);

  TrajectoryEvaluation evaluation;
  evaluation.options = options;
  evaluation.estimated_poses = estimate.size();
  evaluation.reference_poses = reference.size();
  evaluation.association = AssociateByTimestamp(estimate, reference, options.max_time_difference);
  evaluation.associated_poses = evaluation.association.size();
  const std::size_t minimum = options.alignment == AlignmentKind::kNone ? 1 : 3;
  RGBDS_CHECK(evaluation.associated_poses >= minimum,
              "only {} poses of {} ({}) have a pose of {} ({}) within {} s, expected at least {} "
              "for {} alignment: check that both trajectories use the same clock and time origin "
              "(a time offset?) and the association limit (Eval.maxTimeDifference)",
              evaluation.associated_poses, options.estimate_name, TimeSpan(estimate),
              options.reference_name, TimeSpan(reference), options.max_time_difference, minimum,
              AlignmentName(options.alignment));

  evaluation.ate = ComputeAbsoluteTrajectoryError(estimate, reference, evaluation.association,
                                                  options.alignment);

  // The rigid part of any alignment cancels in RPE; a Sim(3) scale does not.
  Trajectory scaled_estimate;
  if (options.alignment == AlignmentKind::kSim3) {
    scaled_estimate = estimate;
    for (StampedPose& pose : scaled_estimate) {
      pose.T_world_cam.translation() *= evaluation.ate.alignment.scale;
    }
  }
  const Trajectory& rpe_estimate =
      options.alignment == AlignmentKind::kSim3 ? scaled_estimate : estimate;
  evaluation.rpe_frame = RelativePoseErrorBy(
      rpe_estimate, reference, evaluation.association, RelativePoseDeltaUnit::kFrames,
      static_cast<double>(options.rpe_frame_delta), options.rpe_all_pairs);
  evaluation.rpe_distance = RelativePoseErrorBy(rpe_estimate, reference, evaluation.association,
                                                RelativePoseDeltaUnit::kMetres,
                                                options.rpe_distance_delta, options.rpe_all_pairs);
  return evaluation;
}

}  // namespace rgbds

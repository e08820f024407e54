#include "rgbds/eval/trajectory_evaluation.h"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "rgbds/core/error.h"
#include "rgbds/io/dataset.h"

namespace rgbds {
namespace {

Eigen::Matrix3d Attitude(double t) {
  return Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d(0.2, 1.0, -0.4).normalized())
      .toRotationMatrix();
}

// Motion capture at 100 Hz over 3 s, moving 1 m/s along x: pose m at m / 100 s, x = 0.01 m.
Trajectory Reference() {
  Trajectory reference;
  for (int m = 0; m <= 300; ++m) {
    reference.push_back({0.01 * m, MakePose(Attitude(0.01 * m), Eigen::Vector3d(0.01 * m, 0, 0))});
  }
  return reference;
}

// A 10 Hz estimate at reference times that travels 10 % too far: pose k at k / 10 s, x = 0.11 k,
// seen from another world frame.
Trajectory TooLongEstimate(const Pose& T_estimate_reference) {
  Trajectory estimate;
  for (int k = 0; k <= 30; ++k) {
    const Pose T_reference_cam = MakePose(Attitude(0.1 * k), Eigen::Vector3d(0.11 * k, 0, 0));
    estimate.push_back({0.1 * k, T_estimate_reference * T_reference_cam});
  }
  return estimate;
}

Pose SomeRigidMotion() {
  return MakePose(Eigen::Matrix3d(Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 2, 3).normalized())),
                  Eigen::Vector3d(-4, 5, 0.5));
}

TEST(EvaluateTrajectory, HandComputedSe3Case) {
  const Trajectory reference = Reference();
  const Trajectory estimate = TooLongEstimate(SomeRigidMotion());
  TrajectoryEvaluationOptions options;
  options.rpe_distance_delta = 0.25;
  const TrajectoryEvaluation evaluation = EvaluateTrajectory(estimate, reference, options);
  EXPECT_EQ(evaluation.estimated_poses, 31u);
  EXPECT_EQ(evaluation.reference_poses, 301u);
  EXPECT_EQ(evaluation.associated_poses, 31u);
  ASSERT_EQ(evaluation.association.size(), 31u);
  EXPECT_EQ(evaluation.association[7], std::make_pair(std::size_t{7}, std::size_t{70}));

  // The best rigid fit of the points 0.11 k onto 0.1 k (k = 0..30, on a line) matches the
  // centroids, x = 1.5: errors 0.01 |k - 15|.
  const ErrorStatistics& ate = evaluation.ate.translation;
  EXPECT_EQ(evaluation.ate.alignment.kind, AlignmentKind::kSE3);
  EXPECT_EQ(evaluation.ate.alignment.scale, 1.0);
  EXPECT_NEAR(ate.rmse, 0.01 * std::sqrt(80.0), 1e-12);  // sum (k - 15)^2 / 31 = 2480 / 31
  EXPECT_NEAR(ate.mean, 0.01 * 240.0 / 31.0, 1e-12);
  EXPECT_NEAR(ate.median, 0.08, 1e-12);
  EXPECT_NEAR(ate.min, 0.0, 1e-12);
  EXPECT_NEAR(ate.max, 0.15, 1e-12);
  ASSERT_EQ(evaluation.ate.errors.size(), 31u);
  EXPECT_NEAR(evaluation.ate.errors[3], 0.12, 1e-12);

  // RPE, frames: 30 steps of 0.11 m for 0.1 m.
  EXPECT_EQ(evaluation.rpe_frame.options.delta_unit, RelativePoseDeltaUnit::kFrames);
  EXPECT_EQ(evaluation.rpe_frame.translation.count, 30u);
  EXPECT_NEAR(evaluation.rpe_frame.translation.rmse, 0.01, 1e-12);
  EXPECT_NEAR(evaluation.rpe_frame.translation.max, 0.01, 1e-12);
  EXPECT_NEAR(evaluation.rpe_frame.rotation_deg.max, 0.0, 1e-9);
  // RPE, 0.25 m of path: anchors every 3 poses (0.3 m) from pose 3 on: 9 pairs, 0.03 m each.
  EXPECT_EQ(evaluation.rpe_distance.options.delta, 0.25);
  EXPECT_EQ(evaluation.rpe_distance.translation.count, 9u);
  EXPECT_EQ(evaluation.rpe_distance.pairs.front(), std::make_pair(std::size_t{3}, std::size_t{6}));
  EXPECT_NEAR(evaluation.rpe_distance.translation.mean, 0.03, 1e-12);
  EXPECT_NEAR(evaluation.rpe_distance.translation.std, 0.0, 1e-12);

  options.rpe_all_pairs = true;
  const TrajectoryEvaluation all_pairs = EvaluateTrajectory(estimate, reference, options);
  EXPECT_EQ(all_pairs.rpe_frame.translation.count, 30u);     // delta 1: the same pairs
  EXPECT_EQ(all_pairs.rpe_distance.translation.count, 28u);  // (i, i + 3), i = 0..27
}

TEST(EvaluateTrajectory, Sim3ScalesTheEstimateForRpeToo) {
  const Trajectory reference = Reference();
  const Trajectory estimate = TooLongEstimate(SomeRigidMotion());
  TrajectoryEvaluationOptions options;
  options.alignment = AlignmentKind::kSim3;
  const TrajectoryEvaluation evaluation = EvaluateTrajectory(estimate, reference, options);
  EXPECT_NEAR(evaluation.ate.alignment.scale, 1.0 / 1.1, 1e-12);
  EXPECT_LT(evaluation.ate.translation.max, 1e-12);
  EXPECT_GT(evaluation.rpe_frame.translation.count, 0u);
  EXPECT_LT(evaluation.rpe_frame.translation.max, 1e-12);
  EXPECT_GT(evaluation.rpe_distance.translation.count, 0u);
  EXPECT_LT(evaluation.rpe_distance.translation.max, 1e-12);
}

TEST(EvaluateTrajectory, NoAlignmentMeasuresTheEstimateAsGiven) {
  const Trajectory reference = Reference();
  const Trajectory estimate = TooLongEstimate(Pose::Identity());
  TrajectoryEvaluationOptions options;
  options.alignment = AlignmentKind::kNone;
  const TrajectoryEvaluation evaluation = EvaluateTrajectory(estimate, reference, options);
  // Errors 0.01 k, k = 0..30: rmse 0.01 sqrt(9455 / 31) = 0.01 sqrt(305).
  EXPECT_NEAR(evaluation.ate.translation.rmse, 0.01 * std::sqrt(305.0), 1e-12);
  EXPECT_NEAR(evaluation.rpe_frame.translation.rmse, 0.01, 1e-12);
}

TEST(EvaluateTrajectory, RpeCanBeTurnedOff) {
  TrajectoryEvaluationOptions options;
  options.rpe_frame_delta = 0;
  options.rpe_distance_delta = 0.0;
  const TrajectoryEvaluation evaluation =
      EvaluateTrajectory(TooLongEstimate(Pose::Identity()), Reference(), options);
  EXPECT_TRUE(evaluation.rpe_frame.pairs.empty());
  EXPECT_EQ(evaluation.rpe_frame.translation.count, 0u);
  EXPECT_TRUE(evaluation.rpe_distance.pairs.empty());
  EXPECT_EQ(evaluation.ate.associated, 31u);
}

TEST(EvaluateTrajectory, OtherClockIsAnErrorThatSaysWhatToCheck) {
  Trajectory estimate = TooLongEstimate(Pose::Identity());
  for (StampedPose& pose : estimate) pose.timestamp += 1000.0;
  TrajectoryEvaluationOptions options;
  options.estimate_name = "run/trajectory.txt";
  options.reference_name = "tum/groundtruth.txt";
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(estimate, Reference(), options),
                        "only 0 poses of run/trajectory.txt (31 poses, 1000.000000 .. 1003.000000 "
                        "s) have a pose of tum/groundtruth.txt (301 poses, 0.000000 .. 3.000000 s)",
                        "within 0.02 s", "at least 3 for se3", "same clock", "time offset");
  // Two associated poses are too few for an alignment, enough for none.
  estimate = TooLongEstimate(Pose::Identity());
  estimate.resize(2);
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(estimate, Reference(), options), "only 2 poses");
  options.alignment = AlignmentKind::kNone;
  EXPECT_EQ(EvaluateTrajectory(estimate, Reference(), options).associated_poses, 2u);
}

TEST(EvaluateTrajectory, InvalidTrajectoriesAreNamed) {
  TrajectoryEvaluationOptions options;
  options.estimate_name = "run/trajectory.txt";
  options.reference_name = "tum/groundtruth.txt";
  Trajectory estimate = TooLongEstimate(Pose::Identity());
  estimate[5].timestamp = estimate[4].timestamp;
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(estimate, Reference(), options),
                        "run/trajectory.txt: pose 5 has timestamp 0.400000, the same as pose 4");
  Trajectory reference = Reference();
  reference[10].T_world_cam.translation().z() = std::nan("");
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(TooLongEstimate(Pose::Identity()), reference, options),
                        "tum/groundtruth.txt: pose 10 (timestamp 0.100000)");
}

TEST(EvaluateTrajectory, OptionsAreChecked) {
  const Trajectory reference = Reference();
  TrajectoryEvaluationOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_time_difference = 0.0;
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(reference, reference, options), "max_time_difference");
  options = {};
  options.rpe_distance_delta = -0.1;
  EXPECT_ERROR_MENTIONS(EvaluateTrajectory(reference, reference, options), "rpe_distance_delta");
}

TEST(EvaluateTrajectory, TumFr1RpyAgainstItsMotionCapture) {
  const std::filesystem::path root = std::filesystem::path(RGBDS_SHARED_DATA) / "tum_fr1_rpy_250";
  if (!std::filesystem::is_directory(root)) GTEST_SKIP() << "shared data " << root << " is absent";
  const auto dataset = OpenDataset(root);
  // The per-frame ground truth (each frame's nearest motion-capture pose, at the frame's time)
  // as the estimate: associated with all 2742 poses, every frame finds that same pose again.
  const Trajectory per_frame = GroundTruthTrajectory(*dataset);
  const TrajectoryEvaluation evaluation =
      EvaluateTrajectory(per_frame, dataset->ReferenceTrajectory());
  EXPECT_EQ(evaluation.reference_poses, 2742u);
  EXPECT_EQ(evaluation.associated_poses, 250u);
  EXPECT_LT(evaluation.ate.translation.max, 1e-9);
  EXPECT_EQ(evaluation.rpe_frame.translation.count, 249u);
  EXPECT_LT(evaluation.rpe_frame.translation.max, 1e-9);
  EXPECT_LT(evaluation.rpe_frame.rotation_deg.max, 1e-6);
  EXPECT_GT(evaluation.rpe_distance.translation.count, 0u);
}

}  // namespace
}  // namespace rgbds

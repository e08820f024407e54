#include "rgbds/eval/trajectory_metrics.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

Trajectory MakeTrajectory(const std::vector<Eigen::Vector3d>& positions, double t0 = 0.0) {
  Trajectory trajectory;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Eigen::Quaterniond rotation(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY()));
    trajectory.push_back({t0 + 0.1 * i, MakePose(rotation, positions[i])});
  }
  return trajectory;
}

TEST(Association, MatchesNearestUniqueTimestampsWithinTheLimit) {
  Trajectory estimate = MakeTrajectory({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}});
  Trajectory truth = estimate;
  truth[0].timestamp += 0.005;  // within 0.02
  truth[1].timestamp += 0.019;  // within
  truth[2].timestamp += 0.03;   // outside: no pair
  truth[3].timestamp -= 0.001;
  const Association association = AssociateByTimestamp(estimate, truth, 0.02);
  ASSERT_EQ(association.size(), 3u);
  EXPECT_EQ(association[0], std::make_pair(std::size_t{0}, std::size_t{0}));
  EXPECT_EQ(association[1], std::make_pair(std::size_t{1}, std::size_t{1}));
  EXPECT_EQ(association[2], std::make_pair(std::size_t{3}, std::size_t{3}));

  // Two estimates competing for one ground-truth pose: the closer one wins, the other stays out.
  Trajectory close_pair = MakeTrajectory({{0, 0, 0}, {0, 0, 0}});
  close_pair[0].timestamp = 1.000;
  close_pair[1].timestamp = 1.012;
  Trajectory single = MakeTrajectory({{0, 0, 0}});
  single[0].timestamp = 1.010;
  const Association contested = AssociateByTimestamp(close_pair, single, 0.02);
  ASSERT_EQ(contested.size(), 1u);
  EXPECT_EQ(contested[0].first, 1u);
}

TEST(Statistics, OddCountAndEmpty) {
  const ErrorStatistics stats = ComputeStatistics({5.0, 1.0, 2.0});
  EXPECT_DOUBLE_EQ(stats.median, 2.0);
  EXPECT_DOUBLE_EQ(stats.mean, 8.0 / 3.0);
  EXPECT_DOUBLE_EQ(stats.rmse, std::sqrt(30.0 / 3.0));
  // Population variance: ((7/3)^2 + (5/3)^2 + (2/3)^2) / 3 = 78 / 27.
  EXPECT_DOUBLE_EQ(stats.std, std::sqrt(78.0 / 27.0));
  const ErrorStatistics none = ComputeStatistics({});
  EXPECT_EQ(none.count, 0u);
  EXPECT_EQ(none.rmse, 0.0);
}

TEST(Statistics, MatchHandComputedValues) {
  const ErrorStatistics stats = ComputeStatistics({3.0, 1.0, 4.0, 2.0});
  EXPECT_EQ(stats.count, 4u);
  EXPECT_DOUBLE_EQ(stats.mean, 2.5);
  EXPECT_DOUBLE_EQ(stats.rmse, std::sqrt(30.0 / 4.0));
  EXPECT_DOUBLE_EQ(stats.median, 2.5);
  EXPECT_DOUBLE_EQ(stats.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(stats.min, 1.0);
  EXPECT_DOUBLE_EQ(stats.max, 4.0);
}

TEST(AbsoluteTrajectoryError, RigidlyMovedGroundTruthHasZeroError) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 50; ++i) {
    positions.emplace_back(std::cos(0.2 * i), std::sin(0.3 * i), 0.05 * i);
  }
  const Trajectory truth = MakeTrajectory(positions);
  const Pose motion =
      MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -2, 0.5).normalized())),
               Eigen::Vector3d(3.0, -7.0, 11.0));
  Trajectory estimate = truth;
  for (StampedPose& pose : estimate) pose.T_world_cam = motion * pose.T_world_cam;
  const AbsoluteTrajectoryError ate =
      ComputeAbsoluteTrajectoryError(estimate, truth, AssociateByTimestamp(estimate, truth));
  EXPECT_EQ(ate.associated, 50u);
  EXPECT_LT(ate.translation.rmse, 1e-9);
  EXPECT_LT(ate.translation.max, 1e-9);
  EXPECT_EQ(ate.alignment.kind, AlignmentKind::kSE3);
  EXPECT_EQ(ate.alignment.scale, 1.0);
  EXPECT_TRUE(ate.alignment.T_reference_estimate.isApprox(motion.inverse(), 1e-9));
}

TEST(AbsoluteTrajectoryError, KnownPerturbationGivesItsExactRmse) {
  // Square corners with a saddle-shaped offset of +-d along z: the offsets have no mean and no
  // first moment, so no rigid motion can reduce them and every error is exactly d.
  const double d = 0.013;
  const std::vector<Eigen::Vector3d> corners = {{1, 1, 0}, {-1, 1, 0}, {-1, -1, 0}, {1, -1, 0}};
  std::vector<Eigen::Vector3d> perturbed;
  for (const Eigen::Vector3d& corner : corners) {
    perturbed.push_back(corner + Eigen::Vector3d(0, 0, d * corner.x() * corner.y()));
  }
  const Trajectory truth = MakeTrajectory(corners);
  Trajectory estimate = MakeTrajectory(perturbed);
  const Pose motion = MakePose(Eigen::Quaterniond(0.3, -0.5, 0.7, 0.1), Eigen::Vector3d(1, 2, 3));
  for (StampedPose& pose : estimate) pose.T_world_cam = motion * pose.T_world_cam;
  const AbsoluteTrajectoryError ate =
      ComputeAbsoluteTrajectoryError(estimate, truth, AssociateByTimestamp(estimate, truth));
  EXPECT_NEAR(ate.translation.rmse, d, 1e-12);
  EXPECT_NEAR(ate.translation.mean, d, 1e-12);
  EXPECT_NEAR(ate.translation.std, 0.0, 1e-12);
}

TEST(AbsoluteTrajectoryError, Sim3UndoesScaleAndMotionAndReportsTheScale) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 30; ++i) {
    positions.emplace_back(0.5 * std::cos(0.3 * i), std::sin(0.2 * i), 0.02 * i);
  }
  const Trajectory truth = MakeTrajectory(positions);
  // A monocular estimate: the true trajectory at 2.5 times its size in another frame.
  const double estimate_scale = 2.5;
  const Pose motion = MakePose(Eigen::Quaterniond(0.3, -0.5, 0.7, 0.1), Eigen::Vector3d(1, 2, 3));
  Trajectory estimate = truth;
  for (StampedPose& pose : estimate) {
    pose.T_world_cam.translation() *= estimate_scale;
    pose.T_world_cam = motion * pose.T_world_cam;
  }
  const Association association = AssociateByTimestamp(estimate, truth);
  const AbsoluteTrajectoryError sim3 =
      ComputeAbsoluteTrajectoryError(estimate, truth, association, AlignmentKind::kSim3);
  EXPECT_EQ(sim3.alignment.kind, AlignmentKind::kSim3);
  EXPECT_NEAR(sim3.alignment.scale, 1.0 / estimate_scale, 1e-12);
  EXPECT_LT(sim3.translation.max, 1e-9);
  // Without scale the error cannot vanish.
  EXPECT_GT(ComputeAbsoluteTrajectoryError(estimate, truth, association).translation.rmse, 0.1);
}

TEST(AbsoluteTrajectoryError, ConcentricCirclesSeparateSe3FromSim3) {
  // Ground truth on a circle of radius r, the estimate at the same angles on radius k r around
  // the same centre. By symmetry the best rigid motion is the identity (the centroids coincide
  // and the cross-covariance is diag(k r^2 / 2, k r^2 / 2, 0), positive semi-definite), so every
  // SE(3) error is |k - 1| r; Sim(3) fits exactly with scale 1 / k.
  const double r = 1.5, k = 1.2;
  const int poses = 12;
  std::vector<Eigen::Vector3d> on_truth, on_estimate;
  for (int i = 0; i < poses; ++i) {
    const double angle = 2.0 * 3.14159265358979323846 * i / poses;
    const Eigen::Vector3d direction(std::cos(angle), std::sin(angle), 0.0);
    on_truth.push_back(Eigen::Vector3d(0.3, -0.2, 1.0) + r * direction);
    on_estimate.push_back(Eigen::Vector3d(0.3, -0.2, 1.0) + k * r * direction);
  }
  const Trajectory truth = MakeTrajectory(on_truth);
  const Trajectory estimate = MakeTrajectory(on_estimate);
  const Association association = AssociateByTimestamp(estimate, truth);

  const AbsoluteTrajectoryError se3 = ComputeAbsoluteTrajectoryError(estimate, truth, association);
  ASSERT_EQ(se3.errors.size(), static_cast<std::size_t>(poses));
  for (double error : se3.errors) EXPECT_NEAR(error, (k - 1.0) * r, 1e-12);
  EXPECT_NEAR(se3.translation.rmse, (k - 1.0) * r, 1e-12);
  EXPECT_NEAR(se3.translation.std, 0.0, 1e-12);

  const AbsoluteTrajectoryError sim3 =
      ComputeAbsoluteTrajectoryError(estimate, truth, association, AlignmentKind::kSim3);
  EXPECT_NEAR(sim3.alignment.scale, 1.0 / k, 1e-12);
  EXPECT_LT(sim3.translation.max, 1e-12);
}

TEST(AbsoluteTrajectoryError, NoAlignmentMeasuresTheOffsetAsIs) {
  const Trajectory truth = MakeTrajectory({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 1}});
  Trajectory estimate = truth;
  for (StampedPose& pose : estimate)
    pose.T_world_cam.translation() += Eigen::Vector3d(0.03, 0.04, 0);
  const Association association = AssociateByTimestamp(estimate, truth);
  const AbsoluteTrajectoryError none =
      ComputeAbsoluteTrajectoryError(estimate, truth, association, AlignmentKind::kNone);
  EXPECT_EQ(none.alignment.kind, AlignmentKind::kNone);
  for (double error : none.errors) EXPECT_NEAR(error, 0.05, 1e-15);
  EXPECT_LT(ComputeAbsoluteTrajectoryError(estimate, truth, association).translation.max, 1e-12);
  // One pose is enough without alignment.
  const Association first = {association.front()};
  EXPECT_NEAR(
      ComputeAbsoluteTrajectoryError(estimate, truth, first, AlignmentKind::kNone).translation.rmse,
      0.05, 1e-15);
}

TEST(AbsoluteTrajectoryError, TooFewAssociatedPosesIsAnError) {
  const Trajectory truth = MakeTrajectory({{0, 0, 0}, {1, 0, 0}});
  EXPECT_ERROR_MENTIONS(
      ComputeAbsoluteTrajectoryError(truth, truth, AssociateByTimestamp(truth, truth)),
      "only 2 of 2 estimated poses are associated by timestamp with the 2 reference poses",
      "at least 3 for se3", "same clock", "time offset", "Eval.maxTimeDifference");
  EXPECT_THROW(ComputeAbsoluteTrajectoryError(truth, truth, {}, AlignmentKind::kNone), Error);
}

TEST(ValidateTrajectory, AcceptsAnOrdinaryTrajectory) {
  EXPECT_NO_THROW(ValidateTrajectory(MakeTrajectory({{0, 0, 0}, {1, 0, 0}}), "run/trajectory.txt"));
}

TEST(ValidateTrajectory, NamesTheSourceIndexAndTimestamp) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Trajectory trajectory = MakeTrajectory({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}});
  EXPECT_ERROR_MENTIONS(ValidateTrajectory({}, "run/trajectory.txt"),
                        "run/trajectory.txt: the trajectory has no poses");

  Trajectory broken = trajectory;
  broken[2].T_world_cam.translation().y() = nan;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(broken, "run/trajectory.txt"),
                        "run/trajectory.txt: pose 2 (timestamp 0.200000) has position (2 nan 0)");
  broken = trajectory;
  broken[1].timestamp = inf;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(broken, "estimate"),
                        "estimate: pose 1 has timestamp inf");
  broken = trajectory;
  broken[3].T_world_cam.linear()(0, 1) = inf;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(broken, "estimate"),
                        "pose 3 (timestamp 0.300000) has a rotation with non-finite entries");
  broken = trajectory;
  broken[1].T_world_cam.linear() *= 1.01;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(broken, "estimate"),
                        "pose 1 (timestamp 0.100000) has a rotation block", "orthonormal");
  broken = trajectory;
  broken[1].T_world_cam.linear() = -broken[1].T_world_cam.linear();  // det -1
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(broken, "estimate"), "det R = -1");
}

TEST(ValidateTrajectory, RepeatedOrUnsortedTimestampsAreErrors) {
  Trajectory trajectory = MakeTrajectory({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}});
  trajectory[2].timestamp = trajectory[1].timestamp;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(trajectory, "gt.txt"),
                        "gt.txt: pose 2 has timestamp 0.100000, the same as pose 1 (0.100000)",
                        "strictly increasing");
  trajectory[2].timestamp = 0.05;
  EXPECT_ERROR_MENTIONS(ValidateTrajectory(trajectory, "gt.txt"),
                        "gt.txt: pose 2 has timestamp 0.050000, before pose 1 (0.100000)");
}

}  // namespace
}  // namespace rgbds

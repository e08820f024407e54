#include "rgbds/eval/trajectory_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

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
  EXPECT_TRUE(ate.T_groundtruth_estimate.isApprox(motion.inverse(), 1e-9));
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

TEST(AbsoluteTrajectoryError, TooFewAssociatedPosesIsAnError) {
  const Trajectory truth = MakeTrajectory({{0, 0, 0}, {1, 0, 0}});
  EXPECT_THROW(ComputeAbsoluteTrajectoryError(truth, truth, AssociateByTimestamp(truth, truth)),
               Error);
}

}  // namespace
}  // namespace rgbds

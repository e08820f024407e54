#include "rgbds/eval/relative_pose_error.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/core/units.h"

namespace rgbds {
namespace {

using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;

Eigen::Matrix3d Rotation(double angle, const Eigen::Vector3d& axis) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// Poses at 10 Hz; rotations that change from pose to pose about changing axes.
Trajectory RotatingTrajectory(const std::vector<Eigen::Vector3d>& positions) {
  Trajectory trajectory;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const double s = static_cast<double>(i);
    const Eigen::Matrix3d rotation = Rotation(0.2 * s + 0.1, Eigen::Vector3d(1, 0.5 * s, -0.3));
    trajectory.push_back({0.1 * s, MakePose(rotation, positions[i])});
  }
  return trajectory;
}

// Positions along x, `step` metres apart.
std::vector<Eigen::Vector3d> Line(int count, double step) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < count; ++i) positions.emplace_back(step * i, 0.0, 0.0);
  return positions;
}

RelativePoseErrorOptions FramesApart(double delta, bool all_pairs = false) {
  RelativePoseErrorOptions options;
  options.delta = delta;
  options.all_pairs = all_pairs;
  return options;
}

RelativePoseErrorOptions Metres(double delta, bool all_pairs = false) {
  RelativePoseErrorOptions options;
  options.delta_unit = RelativePoseDeltaUnit::kMetres;
  options.delta = delta;
  options.all_pairs = all_pairs;
  return options;
}

TEST(RelativePoseError, TooLongStepsGiveTheStepErrorPerPair) {
  // Ground truth moves 1 m along x per frame, the estimate 1.1 m, with the same rotations: every
  // relative translation is 0.1 m too long, whatever the rotations are.
  const Trajectory truth = RotatingTrajectory(Line(8, 1.0));
  const Trajectory estimate = RotatingTrajectory(Line(8, 1.1));
  const RelativePoseError rpe =
      ComputeRelativePoseError(estimate, truth, AssociateByTimestamp(estimate, truth));
  ASSERT_EQ(rpe.pairs.size(), 7u);
  for (std::size_t k = 0; k < rpe.pairs.size(); ++k) {
    EXPECT_EQ(rpe.pairs[k], std::make_pair(k, k + 1));
    EXPECT_NEAR(rpe.translation_errors[k], 0.1, 1e-12);
    EXPECT_NEAR(rpe.rotation_errors_deg[k], 0.0, 1e-9);
  }
  EXPECT_NEAR(rpe.translation.rmse, 0.1, 1e-12);
  EXPECT_EQ(rpe.translation.count, 7u);
  EXPECT_EQ(rpe.rotation_deg.count, 7u);
}

TEST(RelativePoseError, ExtraYawPerFrameIsTheRotationError) {
  // The estimate turns about the world z axis by theta more per frame: P_i = Rz(i theta) Q_i. Then
  // E = Q_j^-1 Rz((j - i) theta) Q_j, a rotation by (j - i) theta, whose translation is
  // R_j^T (Rz q_j - q_j), of length 2 sin((j - i) theta / 2) |q_j in the xy plane|.
  const double theta = 0.7 * kPi / 180.0;
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 10; ++i) positions.emplace_back(0.3 * i, 1.0 - 0.1 * i, 0.5 + 0.05 * i * i);
  const Trajectory truth = RotatingTrajectory(positions);
  Trajectory estimate = truth;
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    const Pose yaw = MakePose(Rotation(theta * static_cast<double>(i), Eigen::Vector3d::UnitZ()),
                              Eigen::Vector3d::Zero());
    estimate[i].T_world_cam = yaw * truth[i].T_world_cam;
  }
  const Association association = AssociateByTimestamp(estimate, truth);
  for (const int delta : {1, 3}) {
    const RelativePoseError rpe =
        ComputeRelativePoseError(estimate, truth, association, FramesApart(delta));
    ASSERT_FALSE(rpe.pairs.empty());
    for (std::size_t k = 0; k < rpe.pairs.size(); ++k) {
      EXPECT_NEAR(rpe.rotation_errors_deg[k], 0.7 * delta, 1e-9);
      const Eigen::Vector3d q_j = positions[rpe.pairs[k].second];
      EXPECT_NEAR(rpe.translation_errors[k],
                  2.0 * std::sin(delta * theta / 2.0) * q_j.head<2>().norm(), 1e-12);
    }
  }
}

TEST(RelativePoseError, InvariantToGlobalRigidMotions) {
  std::vector<Eigen::Vector3d> positions, noisy;
  for (int i = 0; i < 40; ++i) {
    positions.emplace_back(std::cos(0.1 * i), std::sin(0.13 * i), 0.01 * i);
    noisy.push_back(positions.back() + 0.01 * Eigen::Vector3d(std::sin(7.0 * i), std::cos(5.0 * i),
                                                              std::sin(3.0 * i)));
  }
  const Trajectory truth = RotatingTrajectory(positions);
  Trajectory estimate = RotatingTrajectory(noisy);
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    estimate[i].T_world_cam.linear() =
        estimate[i].T_world_cam.linear() * Rotation(0.01 * std::sin(2.0 * i), {1, 1, 0});
  }
  const Pose motion = MakePose(Rotation(2.0, {1, -2, 0.5}), Eigen::Vector3d(3.0, -7.0, 11.0));
  const Pose other_motion = MakePose(Rotation(-1.0, {0, 1, 1}), Eigen::Vector3d(-1.0, 0.5, 2.0));
  Trajectory moved_estimate = estimate;
  for (StampedPose& pose : moved_estimate) pose.T_world_cam = motion * pose.T_world_cam;
  Trajectory moved_truth = truth;
  for (StampedPose& pose : moved_truth) pose.T_world_cam = other_motion * pose.T_world_cam;

  const Association association = AssociateByTimestamp(estimate, truth);
  for (const RelativePoseErrorOptions& options :
       {FramesApart(1), FramesApart(4, true), Metres(0.3)}) {
    const RelativePoseError original =
        ComputeRelativePoseError(estimate, truth, association, options);
    const RelativePoseError moved =
        ComputeRelativePoseError(moved_estimate, moved_truth, association, options);
    ASSERT_FALSE(original.pairs.empty());
    ASSERT_EQ(original.pairs, moved.pairs);
    EXPECT_GT(original.translation.rmse, 1e-3);
    EXPECT_GT(original.rotation_deg.rmse, 1e-3);
    for (std::size_t k = 0; k < original.pairs.size(); ++k) {
      EXPECT_NEAR(moved.translation_errors[k], original.translation_errors[k], 1e-12);
      EXPECT_NEAR(moved.rotation_errors_deg[k], original.rotation_errors_deg[k], 1e-9);
    }
  }
}

TEST(RelativePoseError, FrameDeltaPairs) {
  const std::vector<Eigen::Vector3d> seven = Line(7, 1.0);
  // evo's consecutive pairs: (0, d), (d, 2d), ...
  EXPECT_EQ(SelectRelativePosePairs(seven, FramesApart(2)), (Pairs{{0, 2}, {2, 4}, {4, 6}}));
  EXPECT_EQ(SelectRelativePosePairs(seven, FramesApart(4)), (Pairs{{0, 4}}));
  EXPECT_EQ(SelectRelativePosePairs(seven, FramesApart(2, true)),
            (Pairs{{0, 2}, {1, 3}, {2, 4}, {3, 5}, {4, 6}}));
  EXPECT_TRUE(SelectRelativePosePairs(seven, FramesApart(7)).empty());

  const Trajectory truth = RotatingTrajectory(Line(7, 1.0));
  const Trajectory estimate = RotatingTrajectory(Line(7, 1.1));
  const RelativePoseError rpe = ComputeRelativePoseError(
      estimate, truth, AssociateByTimestamp(estimate, truth), FramesApart(2, true));
  ASSERT_EQ(rpe.translation_errors.size(), 5u);
  for (double error : rpe.translation_errors) EXPECT_NEAR(error, 0.2, 1e-12);
}

TEST(RelativePoseError, DistanceDeltaPairsOnEvenSteps) {
  const std::vector<Eigen::Vector3d> ten = Line(10, 1.0);
  // Consecutive (evo's rule): the path sum reaches 2.5 at poses 3, 6, 9 (the sum restarting at
  // each); pairs join them. Pose 0 is not an anchor.
  EXPECT_EQ(SelectRelativePosePairs(ten, Metres(2.5)), (Pairs{{3, 6}, {6, 9}}));
  // Exactly reaching the length counts (>=).
  EXPECT_EQ(SelectRelativePosePairs(ten, Metres(2.0)), (Pairs{{2, 4}, {4, 6}, {6, 8}}));
  // All pairs: from every pose, the first pose at least 2.5 m of path on.
  Pairs expected;
  for (std::size_t i = 0; i + 3 < 10; ++i) expected.emplace_back(i, i + 3);
  EXPECT_EQ(SelectRelativePosePairs(ten, Metres(2.5, true)), expected);
  EXPECT_TRUE(SelectRelativePosePairs(ten, Metres(9.5, true)).empty());
  EXPECT_TRUE(SelectRelativePosePairs(ten, Metres(5.0)).empty());  // one anchor, at 5

  const Trajectory truth = RotatingTrajectory(Line(10, 1.0));
  const Trajectory estimate = RotatingTrajectory(Line(10, 1.1));
  const RelativePoseError rpe =
      ComputeRelativePoseError(estimate, truth, AssociateByTimestamp(estimate, truth), Metres(2.5));
  ASSERT_EQ(rpe.translation_errors.size(), 2u);
  for (double error : rpe.translation_errors) EXPECT_NEAR(error, 0.3, 1e-12);
}

TEST(RelativePoseError, DistanceDeltaPairsOnUnevenSteps) {
  // Steps 0.5, 0.2, 1.3, 0.1, 1.4 along x.
  const std::vector<Eigen::Vector3d> positions = {{0, 0, 0},   {0.5, 0, 0}, {0.7, 0, 0},
                                                  {2.0, 0, 0}, {2.1, 0, 0}, {3.5, 0, 0}};
  // Sums: 0.5, 0.7, 2.0 -> anchor 3; 0.1, 1.5 -> anchor 5.
  EXPECT_EQ(SelectRelativePosePairs(positions, Metres(1.0)), (Pairs{{3, 5}}));
  EXPECT_EQ(SelectRelativePosePairs(positions, Metres(1.0, true)),
            (Pairs{{0, 3}, {1, 3}, {2, 3}, {3, 5}, {4, 5}}));
  // The path, not the straight distance: out 1 m and back is 2 m of path.
  const std::vector<Eigen::Vector3d> out_and_back = {{0, 0, 0}, {1, 0, 0}, {0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(SelectRelativePosePairs(out_and_back, Metres(2.0, true)), (Pairs{{0, 2}, {1, 3}}));
}

TEST(RelativePoseError, DistancePairsFollowTheReferencePath) {
  // The estimate covers three times the distance; the pairs are those of the reference.
  const Trajectory truth = RotatingTrajectory(Line(10, 1.0));
  const Trajectory estimate = RotatingTrajectory(Line(10, 3.0));
  const RelativePoseError rpe =
      ComputeRelativePoseError(estimate, truth, AssociateByTimestamp(estimate, truth), Metres(2.5));
  EXPECT_EQ(rpe.pairs, (Pairs{{3, 6}, {6, 9}}));
  for (double error : rpe.translation_errors) EXPECT_NEAR(error, 6.0, 1e-12);
}

TEST(RelativePoseError, PairsIndexTheAssociation) {
  const Trajectory truth = RotatingTrajectory(Line(5, 1.0));
  // Two unmatched estimates first (far in time), then the truth's times with 1.1 m steps.
  Trajectory estimate = RotatingTrajectory(Line(5, 1.1));
  estimate.insert(estimate.begin(), {{-20.0, Pose::Identity()}, {-10.0, Pose::Identity()}});
  const Association association = AssociateByTimestamp(estimate, truth);
  ASSERT_EQ(association.size(), 5u);
  EXPECT_EQ(association[0], std::make_pair(std::size_t{2}, std::size_t{0}));
  const RelativePoseError rpe = ComputeRelativePoseError(estimate, truth, association);
  ASSERT_EQ(rpe.pairs.size(), 4u);
  for (double error : rpe.translation_errors) EXPECT_NEAR(error, 0.1, 1e-12);
}

TEST(RelativePoseError, NoPairsIsNotAnError) {
  const Trajectory truth = RotatingTrajectory(Line(3, 1.0));
  const RelativePoseError rpe =
      ComputeRelativePoseError(truth, truth, AssociateByTimestamp(truth, truth), FramesApart(5));
  EXPECT_TRUE(rpe.pairs.empty());
  EXPECT_EQ(rpe.translation.count, 0u);
  EXPECT_EQ(rpe.options.delta, 5.0);
}

TEST(RelativePoseError, OptionsAreChecked) {
  EXPECT_NO_THROW(FramesApart(3).Check());
  EXPECT_THROW(FramesApart(0).Check(), Error);
  EXPECT_THROW(FramesApart(1.5).Check(), Error);
  EXPECT_THROW(Metres(0.0).Check(), Error);
  EXPECT_THROW(Metres(-1.0).Check(), Error);
  EXPECT_THROW(Metres(std::nan("")).Check(), Error);
  const Trajectory truth = RotatingTrajectory(Line(3, 1.0));
  EXPECT_THROW(
      ComputeRelativePoseError(truth, truth, AssociateByTimestamp(truth, truth), FramesApart(0.5)),
      Error);
}

TEST(RotationAngleDegrees, SmallAndLargeAngles) {
  const Eigen::Vector3d axis(0.3, -1.0, 2.0);
  EXPECT_EQ(RotationAngleDegrees(Eigen::Matrix3d::Identity()), 0.0);
  // acos((trace - 1) / 2) would lose these to rounding.
  EXPECT_NEAR(RotationAngleDegrees(Rotation(1e-7, axis)), 1e-7 * 180.0 / kPi, 1e-18);
  EXPECT_NEAR(RotationAngleDegrees(Rotation(-2e-5, axis)), 2e-5 * 180.0 / kPi, 1e-16);
  EXPECT_NEAR(RotationAngleDegrees(Rotation(kPi / 3.0, axis)), 60.0, 1e-12);
  EXPECT_NEAR(RotationAngleDegrees(Rotation(179.0 * kPi / 180.0, axis)), 179.0, 1e-9);
  EXPECT_NEAR(RotationAngleDegrees(Rotation(kPi, axis)), 180.0, 1e-9);
  // 270 degrees one way is 90 the other.
  EXPECT_NEAR(RotationAngleDegrees(Rotation(1.5 * kPi, axis)), 90.0, 1e-9);
}

}  // namespace
}  // namespace rgbds

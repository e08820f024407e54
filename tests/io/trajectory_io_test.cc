#include "rgbds/io/trajectory_io.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "io_test_support.h"

namespace rgbds {
namespace {

using test::ExpectPoseNear;
using test::MatrixBlock;
using test::MatrixLine;
using test::TempDir;
using test::TestPose;
using test::WriteText;

TEST(TrajectoryIo, TumRoundTripIsExact) {
  TempDir dir;
  Trajectory written;
  for (int i = 0; i < 20; ++i) {
    // Rotations past 180 degrees exercise the qw >= 0 sign choice.
    const Pose pose =
        MakePose(Eigen::AngleAxisd(0.37 * i, Eigen::Vector3d(1.0, -2.0, 0.5).normalized())
                     .toRotationMatrix(),
                 Eigen::Vector3d(1.234567890123 * i, -0.000123456789 * i, 98.7654321 - i));
    written.push_back({1305031229.528748 + i / 30.0, pose});
  }
  WriteTumTrajectory(dir / "trajectory.txt", written);
  const Trajectory read = ReadTumTrajectory(dir / "trajectory.txt");
  ASSERT_EQ(read.size(), written.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    EXPECT_NEAR(read[i].timestamp, written[i].timestamp, 1e-6);  // written with 6 decimals
    ExpectPoseNear(read[i].T_world_cam, written[i].T_world_cam, 1e-9);
  }
}

TEST(TrajectoryIo, WritesTumLinesWithCanonicalQuaternion) {
  TempDir dir;
  // 180 degrees about z plus a little about x: qw is negative for one of the two signs.
  const Pose pose = MakePose(Eigen::Quaterniond(-0.1, 0.0, 0.0, 0.995).normalized(),
                             Eigen::Vector3d(0.1, 0.2, 0.3));
  WriteTumTrajectory(dir / "t.txt", {{12.5, pose}});
  std::ifstream stream(dir / "t.txt");
  std::string header, line;
  std::getline(stream, header);
  std::getline(stream, line);
  EXPECT_EQ(header[0], '#');
  std::istringstream fields(line);
  std::string timestamp;
  double tx, ty, tz, qx, qy, qz, qw;
  fields >> timestamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
  EXPECT_EQ(timestamp, "12.500000");
  EXPECT_EQ(tx, 0.1);
  EXPECT_EQ(ty, 0.2);
  EXPECT_EQ(tz, 0.3);
  EXPECT_GE(qw, 0.0);
  EXPECT_NEAR(std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw), 1.0, 1e-15);
}

TEST(TrajectoryIo, ReadsHandWrittenTumLineExactly) {
  TempDir dir;
  WriteText(dir / "gt.txt",
            "# ground truth trajectory\n"
            "# timestamp tx ty tz qx qy qz qw\n"
            "1305031225.9334 1.3357 0.6698 1.6180 0 0 0 1\n"
            "\n"
            "1305031226.0000 -1 2 +3 0.5 0.5 0.5 0.5\r\n"
            "1305031226.5000 0 0 0 1 0 0 0\n");
  const Trajectory trajectory = ReadTumTrajectory(dir / "gt.txt");
  ASSERT_EQ(trajectory.size(), 3u);
  EXPECT_EQ(trajectory[0].timestamp, 1305031225.9334);
  EXPECT_EQ(trajectory[0].T_world_cam.translation(), Eigen::Vector3d(1.3357, 0.6698, 1.6180));
  EXPECT_EQ(trajectory[0].T_world_cam.linear(), Eigen::Matrix3d::Identity());
  // (0.5, 0.5, 0.5, 0.5) is the rotation cycling x -> y -> z.
  Eigen::Matrix3d cycle;
  cycle << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  EXPECT_EQ(trajectory[1].T_world_cam.translation(), Eigen::Vector3d(-1, 2, 3));
  EXPECT_LT((trajectory[1].T_world_cam.linear() - cycle).cwiseAbs().maxCoeff(), 1e-15);
  // qx = 1: 180 degrees about x.
  EXPECT_LT(
      (trajectory[2].T_world_cam.linear() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix())
          .cwiseAbs()
          .maxCoeff(),
      1e-15);
}

TEST(TrajectoryIo, TumErrorsNameFileAndLine) {
  TempDir dir;
  WriteText(dir / "short.txt", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadTumTrajectory(dir / "short.txt"), "short.txt:2: found 7 fields");
  WriteText(dir / "word.txt", "1.0 0 0 zero 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadTumTrajectory(dir / "word.txt"), "word.txt:1: 'zero' is not a number");
  WriteText(dir / "nan.txt", "1.0 0 0 nan 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadTumTrajectory(dir / "nan.txt"), "nan.txt:1: 'nan' is not finite");
  WriteText(dir / "norm.txt", "1.0 0 0 0 0 0 0 2\n");
  EXPECT_RGBDS_ERROR(ReadTumTrajectory(dir / "norm.txt"), "norm.txt:1: quaternion");
  EXPECT_RGBDS_ERROR(ReadTumTrajectory(dir / "absent.txt"), "absent.txt does not exist");
}

TEST(TrajectoryIo, AcceptsFourDecimalQuaternions) {
  TempDir dir;
  // A real TUM ground-truth line: the quaternion is rounded to 4 decimals.
  WriteText(dir / "gt.txt", "1305031225.9334 1.3357 0.6698 1.6180 0.6504 0.6012 -0.3056 -0.3496\n");
  const Trajectory trajectory = ReadTumTrajectory(dir / "gt.txt");
  ASSERT_EQ(trajectory.size(), 1u);
  const Eigen::Matrix3d rotation = trajectory[0].T_world_cam.linear();
  EXPECT_LT((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(TrajectoryIo, MatrixTrajectoryReadsRowMajorLines) {
  TempDir dir;
  std::string text;
  for (int i = 0; i < 5; ++i) text += MatrixLine(TestPose(i));
  WriteText(dir / "traj.txt", text + "\n\n");  // trailing blank lines are tolerated
  const Trajectory trajectory = ReadMatrixTrajectory(dir / "traj.txt", 10.0);
  ASSERT_EQ(trajectory.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(trajectory[i].timestamp, i / 10.0);
    ExpectPoseNear(trajectory[i].T_world_cam, TestPose(i), 1e-12);
  }
}

TEST(TrajectoryIo, MatrixTrajectoryReorthonormalisesRoundedRotations) {
  TempDir dir;
  // 6 significant digits, as some releases write.
  const Eigen::Matrix4d matrix = TestPose(3).matrix();
  std::string line;
  for (int i = 0; i < 16; ++i) line += fmt::format("{:.6g} ", matrix(i / 4, i % 4));
  WriteText(dir / "traj.txt", line + "\n");
  const Trajectory trajectory = ReadMatrixTrajectory(dir / "traj.txt");
  ASSERT_EQ(trajectory.size(), 1u);
  const Eigen::Matrix3d rotation = trajectory[0].T_world_cam.linear();
  EXPECT_LT((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  ExpectPoseNear(trajectory[0].T_world_cam, TestPose(3), 1e-5);
}

TEST(TrajectoryIo, MatrixTrajectoryErrors) {
  TempDir dir;
  WriteText(dir / "malformed.txt", MatrixLine(TestPose(0)) + "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\n");
  EXPECT_RGBDS_ERROR(ReadMatrixTrajectory(dir / "malformed.txt"),
                     "malformed.txt:2: found 15 numbers, expected 16");
  WriteText(dir / "inf.txt", "1 0 0 0 0 1 0 0 0 0 1 -inf 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadMatrixTrajectory(dir / "inf.txt"), "inf.txt:1: pose has non-finite");
  WriteText(dir / "scaled.txt", "2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadMatrixTrajectory(dir / "scaled.txt"),
                     "scaled.txt:1: pose is not a rigid transform");
  WriteText(dir / "mirror.txt", "-1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadMatrixTrajectory(dir / "mirror.txt"), "mirror.txt:1: pose is not a rigid");
  WriteText(dir / "row.txt", "1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1\n");
  EXPECT_RGBDS_ERROR(ReadMatrixTrajectory(dir / "row.txt"), "row.txt:1: pose is not a rigid");
}

TEST(TrajectoryIo, MatrixPoseFileOfFourLines) {
  TempDir dir;
  WriteText(dir / "0.txt", MatrixBlock(TestPose(2)));
  Pose pose;
  ASSERT_TRUE(ReadMatrixPose(dir / "0.txt", &pose));
  ExpectPoseNear(pose, TestPose(2), 1e-12);
}

TEST(TrajectoryIo, MatrixPoseOfMinusInfinityMeansNoGroundTruth) {
  TempDir dir;
  std::string text;
  for (int row = 0; row < 4; ++row) text += "-inf -inf -inf -inf\n";
  WriteText(dir / "bad.txt", text);
  Pose pose = Pose::Identity();
  EXPECT_FALSE(ReadMatrixPose(dir / "bad.txt", &pose));
  WriteText(dir / "short.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
  EXPECT_RGBDS_ERROR(ReadMatrixPose(dir / "short.txt", &pose), "short.txt: found 12 numbers");
  WriteText(dir / "skew.txt", "1 0.1 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_RGBDS_ERROR(ReadMatrixPose(dir / "skew.txt", &pose), "skew.txt: pose is not a rigid");
}

}  // namespace
}  // namespace rgbds

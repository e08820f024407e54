#include "rgbds/core/pose.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace rgbds {
namespace {

TEST(Pose, ValidRigidTransformAcceptsRotationsAndRejectsTheRest) {
  const Pose pose = MakePose(Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(IsValidRigidTransform(pose.matrix()));

  Eigen::Matrix4d scaled = pose.matrix();
  scaled.topLeftCorner<3, 3>() *= 1.1;
  EXPECT_FALSE(IsValidRigidTransform(scaled));

  Eigen::Matrix4d reflected = pose.matrix();
  reflected.col(0) *= -1.0;
  EXPECT_FALSE(IsValidRigidTransform(reflected));

  Eigen::Matrix4d not_finite = pose.matrix();
  not_finite(1, 3) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(IsValidRigidTransform(not_finite));

  Eigen::Matrix4d bad_last_row = pose.matrix();
  bad_last_row(3, 0) = 0.5;
  EXPECT_FALSE(IsValidRigidTransform(bad_last_row));
}

TEST(Pose, NearestRotationRepairsRoundedMatrices) {
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Matrix3d rounded = rotation;
  for (int i = 0; i < 9; ++i) rounded.data()[i] = std::round(rounded.data()[i] * 1e4) / 1e4;
  const Eigen::Matrix3d repaired = NearestRotation(rounded);
  EXPECT_LT((repaired.transpose() * repaired - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(repaired.determinant(), 1.0, 1e-12);
  EXPECT_LT((repaired - rotation).norm(), 1e-4);
}

TEST(Pose, RigidTransformErrorMeasuresTheDeviation) {
  const Pose pose = MakePose(Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2), Eigen::Vector3d(1, 2, 3));
  EXPECT_LT(RigidTransformError(pose.matrix()), 1e-15);

  Eigen::Matrix4d scaled = pose.matrix();
  scaled.topLeftCorner<3, 3>() *= 1.001;  // R^T R = 1.002001 I
  EXPECT_NEAR(RigidTransformError(scaled), 0.002001, 1e-12);
  EXPECT_FALSE(IsValidRigidTransform(scaled, 0.002));
  EXPECT_TRUE(IsValidRigidTransform(scaled, 0.0021));

  Eigen::Matrix4d bad_last_row = pose.matrix();
  bad_last_row(3, 2) = 0.01;
  EXPECT_NEAR(RigidTransformError(bad_last_row), 0.01, 1e-15);

  Eigen::Matrix4d reflected = pose.matrix();
  reflected.col(1) *= -1.0;
  EXPECT_EQ(RigidTransformError(reflected), std::numeric_limits<double>::infinity());
  Eigen::Matrix4d not_finite = pose.matrix();
  not_finite(0, 0) = std::nan("");
  EXPECT_EQ(RigidTransformError(not_finite), std::numeric_limits<double>::infinity());
}

TEST(Pose, RenormalisedRepairsASlightlyNonOrthonormalRotation) {
  const Pose pose = MakePose(Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE((Renormalised(pose).matrix() - pose.matrix()).isZero(1e-15));
  Pose skewed = pose;
  skewed.linear()(0, 1) += 1e-6;
  skewed.linear()(2, 2) *= 1.0 + 2e-6;
  ASSERT_GT(RigidTransformError(skewed.matrix()), 1e-6);
  const Pose repaired = Renormalised(skewed);
  EXPECT_LT(RigidTransformError(repaired.matrix()), 1e-15);
  EXPECT_TRUE((repaired.matrix() - pose.matrix()).isZero(1e-5));
  EXPECT_EQ(repaired.translation(), pose.translation());
}

// The tracker's round trip: a frame's pose relative to its reference keyframe,
// T_cam_reference = T_cam_world * T_reference_world^-1, composed back with the keyframe's pose
// for the next keyframe. Isometry3d::inverse() transposes the rotation, so without
// renormalisation each round trip doubles a rotation's non-orthonormality (a 100k-frame run
// reached 1.6e-3 and stopped); renormalised, it stays at round-off.
TEST(Pose, RenormalisedRoundTripsThroughAKeyframeDoNotCompound) {
  const Pose camera = MakePose(Eigen::Quaterniond(0.7, -0.2, 0.4, 0.1), Eigen::Vector3d(0.5, 0, 1));
  Pose keyframe = camera;
  keyframe.linear()(1, 0) += 1e-12;  // round-off from somewhere
  Pose raw = keyframe;
  for (int k = 0; k < 35; ++k) {
    raw = (camera * raw.inverse()) * raw;
    keyframe = Renormalised(Renormalised(camera * keyframe.inverse()) * keyframe);
  }
  EXPECT_GT(RigidTransformError(raw.matrix()), 1e-3);
  EXPECT_LT(RigidTransformError(keyframe.matrix()), 1e-14);
  EXPECT_TRUE((keyframe.matrix() - camera.matrix()).isZero(1e-12));
}

}  // namespace
}  // namespace rgbds

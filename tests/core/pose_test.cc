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

}  // namespace
}  // namespace rgbds

#include "rgbds/eval/trajectory_alignment.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

Eigen::Matrix3Xd Columns(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Matrix3Xd matrix(3, points.size());
  for (std::size_t k = 0; k < points.size(); ++k) matrix.col(k) = points[k];
  return matrix;
}

// A non-degenerate cloud (no symmetry, not planar).
Eigen::Matrix3Xd Cloud() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 20; ++i) {
    points.emplace_back(std::cos(0.4 * i), std::sin(0.7 * i) + 0.1 * i, 0.05 * i * i - 0.3);
  }
  return Columns(points);
}

Pose SomeMotion() {
  return MakePose(
      Eigen::Quaterniond(Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -2, 0.5).normalized())),
      Eigen::Vector3d(3.0, -7.0, 11.0));
}

TEST(AlignmentName, RoundTrips) {
  for (AlignmentKind kind : {AlignmentKind::kSE3, AlignmentKind::kSim3, AlignmentKind::kNone}) {
    EXPECT_EQ(ParseAlignmentKind(AlignmentName(kind)), kind);
  }
  EXPECT_EQ(AlignmentName(AlignmentKind::kSim3), "sim3");
  try {
    ParseAlignmentKind("umeyama");
    ADD_FAILURE() << "expected an error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("'umeyama' is unknown, expected se3, sim3 or none"),
              std::string::npos)
        << error.what();
  }
}

TEST(AlignPositions, Se3RecoversARigidMotion) {
  const Eigen::Matrix3Xd reference = Cloud();
  // estimate = motion^-1 * reference, so the alignment is the motion itself.
  const Pose motion = SomeMotion();
  const Eigen::Matrix3Xd estimate = motion.inverse() * reference;
  const TrajectoryAlignment alignment = AlignPositions(estimate, reference, AlignmentKind::kSE3);
  EXPECT_EQ(alignment.kind, AlignmentKind::kSE3);
  EXPECT_EQ(alignment.scale, 1.0);
  EXPECT_TRUE(alignment.T_reference_estimate.isApprox(motion, 1e-12));
  for (Eigen::Index k = 0; k < reference.cols(); ++k) {
    EXPECT_LT((alignment.Apply(Eigen::Vector3d(estimate.col(k))) - reference.col(k)).norm(), 1e-9);
  }
}

TEST(AlignPositions, Sim3RecoversScaleAndMotion) {
  const Eigen::Matrix3Xd reference = Cloud();
  const double scale = 0.37;
  const Pose motion = SomeMotion();
  // reference = scale * R * estimate + t  <=>  estimate = R^T (reference - t) / scale.
  const Eigen::Matrix3Xd estimate = (motion.inverse() * reference) / scale;
  const TrajectoryAlignment alignment = AlignPositions(estimate, reference, AlignmentKind::kSim3);
  EXPECT_NEAR(alignment.scale, scale, 1e-12);
  EXPECT_TRUE(alignment.T_reference_estimate.isApprox(motion, 1e-12));
  for (Eigen::Index k = 0; k < reference.cols(); ++k) {
    EXPECT_LT((alignment.Apply(Eigen::Vector3d(estimate.col(k))) - reference.col(k)).norm(), 1e-9);
  }
  // A pose: rotation R * R_cam, position as the point.
  const Pose T_world_cam =
      MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())),
               Eigen::Vector3d(1, 2, 3));
  const Pose aligned = alignment.Apply(T_world_cam);
  EXPECT_TRUE(aligned.linear().isApprox(motion.linear() * T_world_cam.linear(), 1e-12));
  EXPECT_TRUE(aligned.translation().isApprox(
      motion.linear() * (scale * Eigen::Vector3d(1, 2, 3)) + motion.translation(), 1e-12));
}

TEST(AlignPositions, MirroredPointsGetAProperRotation) {
  // Reference: +-a x, +-b y, +-c z (a > b > c). Estimate: the same points mirrored in x, i.e.
  // (-+a, 0, 0) paired with (+-a, 0, 0). A reflection would fit exactly; the best rotation is
  // a half turn about y, diag(-1, 1, -1) (it keeps the two largest axes: trace a^2 + b^2 - c^2 of
  // the cross-covariance), which leaves the z pair 2c apart.
  const double a = 3.0, b = 2.0, c = 1.0;
  const std::vector<Eigen::Vector3d> reference = {{a, 0, 0},  {-a, 0, 0}, {0, b, 0},
                                                  {0, -b, 0}, {0, 0, c},  {0, 0, -c}};
  std::vector<Eigen::Vector3d> mirrored;
  for (const Eigen::Vector3d& p : reference) mirrored.emplace_back(-p.x(), p.y(), p.z());

  const TrajectoryAlignment rigid =
      AlignPositions(Columns(mirrored), Columns(reference), AlignmentKind::kSE3);
  EXPECT_NEAR(rigid.T_reference_estimate.linear().determinant(), 1.0, 1e-12);
  EXPECT_TRUE(rigid.T_reference_estimate.linear().isApprox(
      Eigen::Vector3d(-1, 1, -1).asDiagonal().toDenseMatrix(), 1e-12));
  EXPECT_LT(rigid.T_reference_estimate.translation().norm(), 1e-12);
  EXPECT_NEAR((rigid.Apply(mirrored[4]) - reference[4]).norm(), 2 * c, 1e-12);
  EXPECT_NEAR((rigid.Apply(mirrored[0]) - reference[0]).norm(), 0.0, 1e-12);

  // Umeyama's scale: trace(D S) / variance = (a^2 + b^2 - c^2) / (a^2 + b^2 + c^2) = 12 / 14.
  const TrajectoryAlignment similar =
      AlignPositions(Columns(mirrored), Columns(reference), AlignmentKind::kSim3);
  EXPECT_NEAR(similar.scale, 12.0 / 14.0, 1e-12);
  EXPECT_NEAR(similar.T_reference_estimate.linear().determinant(), 1.0, 1e-12);
}

TEST(AlignPositions, NoneIsTheIdentity) {
  const Eigen::Matrix3Xd reference = Cloud();
  const TrajectoryAlignment alignment =
      AlignPositions(reference * 2.0, reference, AlignmentKind::kNone);
  EXPECT_EQ(alignment.kind, AlignmentKind::kNone);
  EXPECT_EQ(alignment.scale, 1.0);
  EXPECT_TRUE(alignment.T_reference_estimate.isApprox(Pose::Identity()));
}

TEST(AlignPositions, DegenerateInputsAreErrors) {
  const Eigen::Matrix3Xd reference = Cloud();
  EXPECT_THROW(AlignPositions(reference.leftCols(5), reference, AlignmentKind::kSE3), Error);
  EXPECT_THROW(AlignPositions(reference.leftCols(2), reference.leftCols(2), AlignmentKind::kSE3),
               Error);
  // A stationary estimate has no scale.
  const Eigen::Matrix3Xd stationary = Eigen::Matrix3Xd::Ones(3, reference.cols());
  EXPECT_THROW(AlignPositions(stationary, reference, AlignmentKind::kSim3), Error);
  // Without scale it aligns (to the reference centroid).
  const TrajectoryAlignment rigid = AlignPositions(stationary, reference, AlignmentKind::kSE3);
  EXPECT_TRUE(rigid.Apply(Eigen::Vector3d::Ones()).isApprox(reference.rowwise().mean(), 1e-12));
}

}  // namespace
}  // namespace rgbds

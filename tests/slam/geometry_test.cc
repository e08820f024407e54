// ProjectIntoView (the local map's visibility test) and the two-view triangulations of the local
// mapper, on hand-built points and keyframes whose answers are known in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>

#include <Eigen/Geometry>

#include "rgbds/core/units.h"
#include "rgbds/slam/map_point.h"
#include "rgbds/slam/orb_matcher.h"
#include "rgbds/slam/triangulation.h"
#include "slam_test_support.h"

namespace rgbds::slam {
namespace {

using test_support::CameraAt;
using test_support::KeypointSpec;
using test_support::MakeFeatures;
using test_support::MakeKeyFrame;
using test_support::TestCalibration;

// A point 2 m in front of the origin camera, seen head-on, valid between 1 and 3 m.
// (A pointer: map points hold atomics and cannot be copied or moved.)
std::unique_ptr<MapPoint> PointOnAxis() {
  auto point = std::make_unique<MapPoint>(0, Eigen::Vector3d(0.0, 0.0, 2.0), 0);
  point->normal = Eigen::Vector3d::UnitZ();
  point->min_distance = 1.0;
  point->max_distance = 3.0;
  return point;
}

TEST(ProjectIntoView, PointInViewGetsItsPixelDisparityLevelAndViewAngle) {
  const auto calibration = TestCalibration();
  const std::unique_ptr<MapPoint> owned = PointOnAxis();
  MapPoint& point = *owned;
  point.p_world = Eigen::Vector3d(0.4, -0.2, 2.0);
  PointProjection projection;
  ASSERT_TRUE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  EXPECT_NEAR(projection.pixel.x(), 500.0 * 0.2 + 319.5, 1e-9);
  EXPECT_NEAR(projection.pixel.y(), 500.0 * -0.1 + 239.5, 1e-9);
  EXPECT_NEAR(projection.u_right, projection.pixel.x() - 40.0 / 2.0, 1e-9);
  const double distance = point.p_world.norm();
  EXPECT_NEAR(projection.view_cos, 2.0 / distance, 1e-12);
  // ORB-SLAM's PredictScale: ceil(log(max_distance / distance) / log(1.2)).
  EXPECT_EQ(projection.level,
            static_cast<int>(std::ceil(std::log(3.0 / distance) / std::log(1.2))));
}

TEST(ProjectIntoView, PointBehindTheCameraIsNotInView) {
  const auto calibration = TestCalibration();
  const std::unique_ptr<MapPoint> owned = PointOnAxis();
  MapPoint& point = *owned;
  point.normal = -Eigen::Vector3d::UnitZ();  // so that only the depth test can reject it
  point.p_world = Eigen::Vector3d(0.0, 0.0, -2.0);
  PointProjection projection;
  EXPECT_FALSE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  // The same point seen from a camera turned around is in view.
  const Pose turned = MakePose(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                               Eigen::Vector3d::Zero());
  EXPECT_TRUE(ProjectIntoView(point, turned, *calibration, &projection));
}

TEST(ProjectIntoView, PointOutsideTheImageIsNotInView) {
  const auto calibration = TestCalibration();
  const std::unique_ptr<MapPoint> owned = PointOnAxis();
  MapPoint& point = *owned;
  PointProjection projection;
  // u = 500 * x / 2 + 319.5: x = 1.3 gives u = 644.5 (width 640), x = -1.3 gives u = -5.5.
  point.p_world = Eigen::Vector3d(1.3, 0.0, 2.0);
  point.normal = point.p_world.normalized();
  EXPECT_FALSE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  point.p_world = Eigen::Vector3d(-1.3, 0.0, 2.0);
  point.normal = point.p_world.normalized();
  EXPECT_FALSE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  // v = 500 * y / 2 + 239.5: y = 1.0 gives v = 489.5 (height 480).
  point.p_world = Eigen::Vector3d(0.0, 1.0, 2.0);
  point.normal = point.p_world.normalized();
  EXPECT_FALSE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  // Just inside the left border.
  point.p_world = Eigen::Vector3d(-1.27, 0.0, 2.0);
  point.normal = point.p_world.normalized();
  EXPECT_TRUE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
}

TEST(ProjectIntoView, PointOutsideItsScaleRangeIsNotInView) {
  const auto calibration = TestCalibration();
  const std::unique_ptr<MapPoint> owned = PointOnAxis();
  MapPoint& point = *owned;  // valid in [0.8 * 1, 1.2 * 3] m
  PointProjection projection;
  EXPECT_FALSE(ProjectIntoView(point, CameraAt({0.0, 0.0, 1.25}), *calibration, &projection));
  EXPECT_TRUE(ProjectIntoView(point, CameraAt({0.0, 0.0, 1.15}), *calibration, &projection));
  EXPECT_EQ(projection.level, 7);  // at 0.85 m: ceil(log(3 / 0.85) / log 1.2) = 7, the last
  EXPECT_TRUE(ProjectIntoView(point, CameraAt({0.0, 0.0, -1.55}), *calibration, &projection));
  EXPECT_EQ(projection.level, 0);  // beyond max_distance the level clamps to 0
  EXPECT_FALSE(ProjectIntoView(point, CameraAt({0.0, 0.0, -1.65}), *calibration, &projection));
}

TEST(ProjectIntoView, PointSeenAtMoreThanSixtyDegreesFromItsNormalIsNotInView) {
  const auto calibration = TestCalibration();
  const std::unique_ptr<MapPoint> owned = PointOnAxis();
  MapPoint& point = *owned;
  PointProjection projection;
  const auto tilted = [](double degrees) {
    const double radians = degrees * kPi / 180.0;
    return Eigen::Vector3d(std::sin(radians), 0.0, std::cos(radians));
  };
  point.normal = tilted(59.0);
  ASSERT_TRUE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
  EXPECT_NEAR(projection.view_cos, std::cos(59.0 * kPi / 180.0), 1e-12);
  point.normal = tilted(61.0);
  EXPECT_FALSE(ProjectIntoView(point, Pose::Identity(), *calibration, &projection));
}

Eigen::Vector2d Normalised(const Pose& T_cam_world, const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p_cam = T_cam_world * p_world;
  return p_cam.head<2>() / p_cam.z();
}

TEST(TriangulateLinear, RecoversAPointFromTwoExactViews) {
  const Eigen::Vector3d p_world(0.3, -0.2, 3.0);
  const Pose T_cam_world_a = Pose::Identity();
  const Pose T_cam_world_b = MakePose(
      Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.1, 1.0, 0.3).normalized()).toRotationMatrix(),
      Eigen::Vector3d(-0.5, 0.1, 0.2));
  const std::optional<Eigen::Vector3d> triangulated =
      TriangulateLinear(T_cam_world_a, Normalised(T_cam_world_a, p_world), T_cam_world_b,
                        Normalised(T_cam_world_b, p_world));
  ASSERT_TRUE(triangulated.has_value());
  EXPECT_LT((*triangulated - p_world).norm(), 1e-9);
}

TEST(TriangulateLinear, ParallelRaysFromTwoCentresHaveNoSolution) {
  // Both cameras look straight ahead from centres 1 m apart: the rays meet at infinity.
  const std::optional<Eigen::Vector3d> triangulated =
      TriangulateLinear(Pose::Identity(), Eigen::Vector2d::Zero(), CameraAt({1.0, 0.0, 0.0}),
                        Eigen::Vector2d::Zero());
  EXPECT_FALSE(triangulated.has_value());
}

// Two keyframes with one keypoint each, at the given pixels and depths.
struct KeyFramePair {
  Map map;
  std::shared_ptr<KeyFrame> a;
  std::shared_ptr<KeyFrame> b;
};

void MakePair(const Pose& T_cam_world_a, const Eigen::Vector2d& pixel_a, float depth_a,
              const Pose& T_cam_world_b, const Eigen::Vector2d& pixel_b, float depth_b,
              KeyFramePair* pair) {
  const auto calibration = TestCalibration();
  test_support::DescriptorSource descriptors(7);
  KeypointSpec spec;
  spec.descriptor = descriptors.Next();
  spec.pixel = pixel_a.cast<float>();
  spec.depth = depth_a;
  pair->a =
      MakeKeyFrame(&pair->map, calibration, MakeFeatures(*calibration, {spec}), T_cam_world_a);
  spec.pixel = pixel_b.cast<float>();
  spec.depth = depth_b;
  pair->b =
      MakeKeyFrame(&pair->map, calibration, MakeFeatures(*calibration, {spec}), T_cam_world_b);
}

Eigen::Vector2d PixelOf(const Pose& T_cam_world, const Eigen::Vector3d& p_world) {
  return 500.0 * Normalised(T_cam_world, p_world) + Eigen::Vector2d(319.5, 239.5);
}

TEST(TriangulateRgbdPair, LargeParallaxIsTriangulatedFromTheRays) {
  // 50 cm apart at 2 m: 14 degrees of parallax, far more than the depth's 2.3 degrees over the
  // 8 cm baseline. The depths are 10 cm off, so a back-projection would be visible.
  const Eigen::Vector3d p_world(0.1, 0.05, 2.0);
  const Pose a = Pose::Identity();
  const Pose b = CameraAt({0.5, 0.0, 0.0});
  KeyFramePair pair;
  MakePair(a, PixelOf(a, p_world), 2.1f, b, PixelOf(b, p_world), 2.1f, &pair);
  const std::optional<Eigen::Vector3d> triangulated =
      TriangulateRgbdPair(*pair.a, 0, *pair.b, 0, test_support::kBaseline);
  ASSERT_TRUE(triangulated.has_value());
  // Keypoint positions are floats: 1e-5 px of rounding is about 1e-6 m here.
  EXPECT_LT((*triangulated - p_world).norm(), 1e-5);
}

TEST(TriangulateRgbdPair, TinyParallaxWithDepthBackProjectsTheCloserKeypoint) {
  // 1 cm apart at 2 m: 0.3 degrees of parallax, less than the depth's. b's depth is the
  // smaller, so its depth parallax is the larger and its back-projection is taken.
  const Eigen::Vector3d p_world(0.1, 0.05, 2.0);
  const Pose a = Pose::Identity();
  const Pose b = CameraAt({0.01, 0.0, 0.0});
  KeyFramePair pair;
  MakePair(a, PixelOf(a, p_world), 2.2f, b, PixelOf(b, p_world), 2.1f, &pair);
  const std::optional<Eigen::Vector3d> point =
      TriangulateRgbdPair(*pair.a, 0, *pair.b, 0, test_support::kBaseline);
  ASSERT_TRUE(point.has_value());
  const Eigen::Vector3d expected =
      pair.b->T_world_cam() * pair.b->features->PointInCamera(0, pair.b->calibration->camera);
  EXPECT_LT((*point - expected).norm(), 1e-9);
  EXPECT_NEAR((b * *point).z(), 2.1, 1e-6);

  // With depth in a only, a's back-projection is taken.
  KeyFramePair only_a;
  MakePair(a, PixelOf(a, p_world), 2.2f, b, PixelOf(b, p_world), -1.0f, &only_a);
  const std::optional<Eigen::Vector3d> from_a =
      TriangulateRgbdPair(*only_a.a, 0, *only_a.b, 0, test_support::kBaseline);
  ASSERT_TRUE(from_a.has_value());
  EXPECT_NEAR(from_a->z(), 2.2, 1e-6);
}

TEST(TriangulateRgbdPair, TinyParallaxWithoutDepthGivesNothing) {
  const Eigen::Vector3d p_world(0.1, 0.05, 2.0);
  const Pose a = Pose::Identity();
  const Pose b = CameraAt({0.01, 0.0, 0.0});
  KeyFramePair pair;
  MakePair(a, PixelOf(a, p_world), -1.0f, b, PixelOf(b, p_world), -1.0f, &pair);
  EXPECT_FALSE(TriangulateRgbdPair(*pair.a, 0, *pair.b, 0, test_support::kBaseline).has_value());
  // The same pair with 50 cm between the cameras is triangulated from the rays alone.
  const Pose far_b = CameraAt({0.5, 0.0, 0.0});
  KeyFramePair wide;
  MakePair(a, PixelOf(a, p_world), -1.0f, far_b, PixelOf(far_b, p_world), -1.0f, &wide);
  const auto triangulated = TriangulateRgbdPair(*wide.a, 0, *wide.b, 0, test_support::kBaseline);
  ASSERT_TRUE(triangulated.has_value());
  EXPECT_LT((*triangulated - p_world).norm(), 1e-5);
}

TEST(TriangulateRgbdPair, RaysThatMeetBehindTheCamerasGiveNothing) {
  // a at the origin looks along x / z = 0.2, b 1 m to its right along x / z = 0.4: the rays
  // diverge in front and their lines meet at (-1, 0, -5), behind both cameras.
  const Pose a = Pose::Identity();
  const Pose b = CameraAt({1.0, 0.0, 0.0});
  KeyFramePair pair;
  MakePair(a, {500.0 * 0.2 + 319.5, 239.5}, -1.0f, b, {500.0 * 0.4 + 319.5, 239.5}, -1.0f, &pair);
  EXPECT_FALSE(TriangulateRgbdPair(*pair.a, 0, *pair.b, 0, test_support::kBaseline).has_value());
  const auto lines_meet = TriangulateLinear(a, {0.2, 0.0}, b, {0.4, 0.0});
  ASSERT_TRUE(lines_meet.has_value());
  EXPECT_LT((*lines_meet - Eigen::Vector3d(-1.0, 0.0, -5.0)).norm(), 1e-9);
}

}  // namespace
}  // namespace rgbds::slam

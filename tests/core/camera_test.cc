#include "rgbds/core/camera.h"

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

TEST(PinholeCamera, ProjectAndBackProjectAreInverse) {
  const PinholeCamera camera(640, 480, 517.3, 516.5, 318.6, 255.3);
  const Eigen::Vector3d p_cam(0.3, -0.2, 1.7);
  const Eigen::Vector2d pixel = camera.Project(p_cam);
  EXPECT_NEAR(pixel.x(), 517.3 * 0.3 / 1.7 + 318.6, 1e-12);
  EXPECT_NEAR(pixel.y(), 516.5 * -0.2 / 1.7 + 255.3, 1e-12);
  EXPECT_TRUE(camera.BackProject(pixel, 1.7).isApprox(p_cam, 1e-12));
}

TEST(PinholeCamera, ResizeKeepsPixelCentresAligned) {
  const PinholeCamera camera(640, 480, 320.0, 320.0, 319.5, 239.5);
  const PinholeCamera half = camera.PyramidLevel(1);
  EXPECT_EQ(half.width(), 320);
  EXPECT_EQ(half.height(), 240);
  EXPECT_DOUBLE_EQ(half.fx(), 160.0);
  // The image centre stays the image centre: (640-1)/2 -> (320-1)/2.
  EXPECT_DOUBLE_EQ(half.cx(), 159.5);
  EXPECT_DOUBLE_EQ(half.cy(), 119.5);
  // A 3D point lands at the scaled position of its full-resolution pixel's area.
  const Eigen::Vector3d p_cam(0.4, 0.1, 2.0);
  const Eigen::Vector2d full = camera.Project(p_cam);
  const Eigen::Vector2d scaled = half.Project(p_cam);
  EXPECT_NEAR(scaled.x(), 0.5 * (full.x() + 0.5) - 0.5, 1e-12);
  EXPECT_NEAR(scaled.y(), 0.5 * (full.y() + 0.5) - 0.5, 1e-12);
  const PinholeCamera quarter = camera.PyramidLevel(2);
  EXPECT_EQ(quarter.width(), 160);
  EXPECT_DOUBLE_EQ(quarter.fy(), 80.0);
}

TEST(PinholeCamera, UndistortInvertsDistort) {
  const PinholeCamera camera(640, 480, 517.3, 516.5, 318.6, 255.3,
                             Distortion{0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  for (double u : {5.0, 100.0, 318.0, 600.0, 635.0}) {
    for (double v : {3.0, 200.0, 470.0}) {
      const Eigen::Vector2d undistorted(u, v);
      const Eigen::Vector2d distorted = camera.Distort(undistorted);
      EXPECT_LT((camera.Undistort(distorted) - undistorted).norm(), 1e-8) << u << " " << v;
    }
  }
  // Distortion is zero at the principal point and moves off-centre pixels.
  EXPECT_LT((camera.Distort({318.6, 255.3}) - Eigen::Vector2d(318.6, 255.3)).norm(), 1e-12);
  EXPECT_GT((camera.Distort({10.0, 10.0}) - Eigen::Vector2d(10.0, 10.0)).norm(), 1.0);
}

TEST(PinholeCamera, CheckRejectsBadIntrinsics) {
  EXPECT_NO_THROW(PinholeCamera(640, 480, 500, 500, 320, 240).Check("test"));
  EXPECT_THROW(PinholeCamera(640, 480, -500, 500, 320, 240).Check("test"), Error);
  EXPECT_THROW(PinholeCamera(0, 480, 500, 500, 320, 240).Check("test"), Error);
  try {
    PinholeCamera(640, 480, 500, 0.0, 320, 240).Check("cam.yaml");
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("cam.yaml"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find("fy"), std::string::npos);
  }
}

}  // namespace
}  // namespace rgbds

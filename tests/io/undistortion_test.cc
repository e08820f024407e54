// Undistorter: whole images of a distorted camera resampled into its pinhole twin.
#include "rgbds/io/undistortion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// TUM fr1's lens (config/tum/fr1.yaml) at 160x120: the corners move by ~9 px.
PinholeCamera Fr1Camera() {
  Distortion d;
  d.k1 = 0.2624;
  d.k2 = -0.9531;
  d.p1 = -0.0054;
  d.p2 = 0.0026;
  d.k3 = 1.1633;
  return PinholeCamera(640, 480, 517.3, 516.5, 318.6, 255.3, d).Resized(160, 120);
}

// A smooth scene seen by the ideal pinhole: colour as a function of the undistorted pixel.
cv::Vec3f SceneColour(double u, double v) {
  return cv::Vec3f(static_cast<float>(0.5 + 0.4 * std::sin(0.07 * u)),
                   static_cast<float>(0.5 + 0.4 * std::cos(0.05 * v)),
                   static_cast<float>(0.5 + 0.2 * std::sin(0.03 * (u + v))));
}

// What the distorted camera records of that scene: its pixel q sees undistorted pixel
// Undistort(q).
cv::Mat DistortedCapture(const PinholeCamera& camera) {
  cv::Mat image(camera.height(), camera.width(), CV_32FC3);
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Eigen::Vector2d p = camera.Undistort(Eigen::Vector2d(u, v));
      image.at<cv::Vec3f>(v, u) = SceneColour(p.x(), p.y());
    }
  }
  return image;
}

TEST(Undistorter, UndistortedCaptureMatchesThePinholeRenderOfTheScene) {
  const PinholeCamera camera = Fr1Camera();
  const Undistorter undistorter(camera);
  EXPECT_TRUE(undistorter.camera().distortion().IsZero());
  EXPECT_EQ(undistorter.camera().fx(), camera.fx());
  EXPECT_EQ(undistorter.camera().cy(), camera.cy());
  const cv::Mat undistorted = undistorter.Colour(DistortedCapture(camera));
  ASSERT_EQ(undistorted.type(), CV_32FC3);
  double worst = 0.0, worst_unresampled = 0.0;
  std::size_t valid = 0;
  const cv::Mat distorted = DistortedCapture(camera);
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      if (undistorter.mask().at<std::uint8_t>(v, u) == 0) {
        EXPECT_EQ(undistorted.at<cv::Vec3f>(v, u), cv::Vec3f(0, 0, 0));
        continue;
      }
      ++valid;
      const cv::Vec3f expected = SceneColour(u, v);
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, std::abs(double(undistorted.at<cv::Vec3f>(v, u)[c]) - expected[c]));
        worst_unresampled = std::max(
            worst_unresampled, std::abs(double(distorted.at<cv::Vec3f>(v, u)[c]) - expected[c]));
      }
    }
  }
  EXPECT_EQ(valid, undistorter.valid_pixels());
  // Bilinear sampling of this smooth pattern errs by 4.8e-4 at most (measured; bound 3x that);
  // the distorted capture itself is 0.074 off near the corners (what training on distorted
  // images suffered).
  EXPECT_LT(worst, 1.5e-3);
  EXPECT_GT(worst_unresampled, 0.05);
  // fr1's lens leaves the corners without a source: 6.7 % of the pixels at 160x120.
  const double invalid = 1.0 - double(valid) / double(camera.width() * camera.height());
  EXPECT_GT(invalid, 0.05);
  EXPECT_LT(invalid, 0.085);
  EXPECT_EQ(undistorter.mask().at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(undistorter.mask().at<std::uint8_t>(60, 80), 255);
}

TEST(Undistorter, DepthAndLabelsAreSampledNotBlended) {
  const PinholeCamera camera = Fr1Camera();
  const Undistorter undistorter(camera);
  // A depth step and three label stripes: every output value must be an input value (or 0
  // outside the mask).
  cv::Mat depth(camera.height(), camera.width(), CV_32FC1);
  cv::Mat labels(camera.height(), camera.width(), CV_16UC1);
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      depth.at<float>(v, u) = u < 70 ? 1.25f : 3.5f;
      labels.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(1 + u / 60);
    }
  }
  const cv::Mat undistorted_depth = undistorter.Nearest(depth);
  const cv::Mat undistorted_labels = undistorter.Nearest(labels);
  ASSERT_EQ(undistorted_depth.type(), CV_32FC1);
  ASSERT_EQ(undistorted_labels.type(), CV_16UC1);
  std::set<float> depths;
  std::set<int> ids;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const bool valid = undistorter.mask().at<std::uint8_t>(v, u) != 0;
      const float z = undistorted_depth.at<float>(v, u);
      const int id = undistorted_labels.at<std::uint16_t>(v, u);
      if (!valid) {
        EXPECT_EQ(z, 0.0f);  // no measurement
        EXPECT_EQ(id, 0);    // void
        continue;
      }
      depths.insert(z);
      ids.insert(id);
    }
  }
  EXPECT_EQ(depths, (std::set<float>{1.25f, 3.5f}));
  EXPECT_EQ(ids, (std::set<int>{1, 2, 3}));
}

TEST(Undistorter, WithoutDistortionEveryPixelIsItsOwnSource) {
  const PinholeCamera camera(64, 48, 50.0, 50.0, 31.5, 23.5);
  const Undistorter undistorter(camera);
  EXPECT_EQ(undistorter.valid_pixels(), std::size_t{64 * 48});
  cv::Mat image(48, 64, CV_8UC3);
  cv::randu(image, 0, 255);
  const cv::Mat out = undistorter.Colour(image);
  EXPECT_EQ(cv::norm(out, image, cv::NORM_INF), 0.0);
}

TEST(Undistorter, AnImageOfAnotherSizeIsAnError) {
  const Undistorter undistorter(Fr1Camera());
  const cv::Mat image(100, 100, CV_8UC3, cv::Scalar::all(0));
  try {
    undistorter.Colour(image);
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("100x100, expected the camera's 160x120"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace rgbds

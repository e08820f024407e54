#include "rgbds/features/feature_matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <iterator>
#include <random>

#include "rgbds/core/error.h"

namespace rgbds::features {
namespace {

// A TUM freiburg1-like camera with its (mostly barrel) distortion.
PinholeCamera DistortedCamera() {
  Distortion distortion;
  distortion.k1 = 0.262383;
  distortion.k2 = -0.953104;
  distortion.p1 = -0.005358;
  distortion.p2 = 0.002628;
  distortion.k3 = 1.163314;
  return PinholeCamera(640, 480, 517.306408, 516.469215, 318.643040, 255.313989, distortion);
}

TEST(HammingDistance, CountsDifferingBits) {
  std::uint8_t zeros[32] = {};
  std::uint8_t ones[32];
  std::fill(std::begin(ones), std::end(ones), 0xff);
  EXPECT_EQ(HammingDistance(zeros, zeros), 0);
  EXPECT_EQ(HammingDistance(zeros, ones), 256);
  std::uint8_t one_bit[32] = {};
  one_bit[31] = 0x80;
  one_bit[0] = 0x01;
  EXPECT_EQ(HammingDistance(zeros, one_bit), 2);

  cv::Mat rows(2, 32, CV_8U, cv::Scalar(0));
  rows.at<std::uint8_t>(1, 5) = 0x0f;
  EXPECT_EQ(HammingDistance(rows, 0, rows, 1), 4);
  EXPECT_EQ(HammingDistance(rows, 1, rows, 1), 0);
}

TEST(UndistortKeypoints, CopiesWithoutDistortion) {
  const PinholeCamera camera(640, 480, 500, 500, 320, 240);
  const std::vector<cv::KeyPoint> keypoints = {cv::KeyPoint(10.5f, 20.25f, 31.0f),
                                               cv::KeyPoint(600.0f, 470.0f, 31.0f)};
  const auto undistorted = UndistortKeypoints(camera, keypoints);
  ASSERT_EQ(undistorted.size(), 2u);
  EXPECT_EQ(undistorted[0], Eigen::Vector2f(10.5f, 20.25f));
  EXPECT_EQ(undistorted[1], Eigen::Vector2f(600.0f, 470.0f));
}

TEST(UndistortKeypoints, InvertsTheCameraDistortion) {
  const PinholeCamera camera = DistortedCamera();
  std::vector<Eigen::Vector2d> truth;
  std::vector<cv::KeyPoint> keypoints;
  for (double y = 20.0; y < 480.0; y += 55.0) {
    for (double x = 20.0; x < 640.0; x += 60.0) {
      truth.emplace_back(x, y);
      const Eigen::Vector2d distorted = camera.Distort(truth.back());
      keypoints.emplace_back(static_cast<float>(distorted.x()), static_cast<float>(distorted.y()),
                             31.0f);
    }
  }
  const auto undistorted = UndistortKeypoints(camera, keypoints);
  ASSERT_EQ(undistorted.size(), truth.size());
  double largest_shift = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR(undistorted[i].x(), truth[i].x(), 2e-3);
    EXPECT_NEAR(undistorted[i].y(), truth[i].y(), 2e-3);
    largest_shift = std::max(
        largest_shift, (truth[i] - Eigen::Vector2d(keypoints[i].pt.x, keypoints[i].pt.y)).norm());
  }
  // The check means something only if the distortion moves points noticeably.
  EXPECT_GT(largest_shift, 5.0);
}

TEST(UndistortedBounds, IsTheImageWithoutDistortion) {
  const ImageBounds bounds = UndistortedBounds(PinholeCamera(640, 480, 500, 500, 320, 240));
  EXPECT_EQ(bounds.min_x, 0.0f);
  EXPECT_EQ(bounds.min_y, 0.0f);
  EXPECT_EQ(bounds.max_x, 640.0f);
  EXPECT_EQ(bounds.max_y, 480.0f);
  EXPECT_TRUE(bounds.Contains(0.0f, 479.5f));
  EXPECT_FALSE(bounds.Contains(640.0f, 10.0f));
}

TEST(UndistortedBounds, HoldsTheUndistortedBorder) {
  const PinholeCamera camera = DistortedCamera();
  const ImageBounds bounds = UndistortedBounds(camera);
  // Allow for the border's bulge between the sampled points.
  constexpr float kSlack = 1.0f;
  for (double t = 0.0; t <= 1.0; t += 0.01) {
    for (const Eigen::Vector2d& pixel :
         {Eigen::Vector2d(640.0 * t, 0.0), Eigen::Vector2d(640.0 * t, 480.0),
          Eigen::Vector2d(0.0, 480.0 * t), Eigen::Vector2d(640.0, 480.0 * t)}) {
      const Eigen::Vector2f undistorted = camera.Undistort(pixel).cast<float>();
      EXPECT_GE(undistorted.x(), bounds.min_x - kSlack);
      EXPECT_LE(undistorted.x(), bounds.max_x + kSlack);
      EXPECT_GE(undistorted.y(), bounds.min_y - kSlack);
      EXPECT_LE(undistorted.y(), bounds.max_y + kSlack);
    }
  }
  EXPECT_NE(bounds.min_x, 0.0f);
}

TEST(FeatureGrid, InAreaEqualsBruteForce) {
  std::mt19937 engine(5);
  std::uniform_real_distribution<float> x_of(-30.0f, 670.0f);
  std::uniform_real_distribution<float> y_of(-30.0f, 510.0f);
  std::uniform_int_distribution<int> level_of(0, 7);
  std::vector<Eigen::Vector2f> points;
  std::vector<int> levels;
  for (int i = 0; i < 3000; ++i) {
    points.emplace_back(x_of(engine), y_of(engine));
    levels.push_back(level_of(engine));
  }
  const ImageBounds bounds{0.0f, 0.0f, 640.0f, 480.0f};
  const FeatureGrid grid(points, levels, bounds);
  EXPECT_EQ(grid.size(), points.size());
  std::uniform_real_distribution<float> radius_of(0.0f, 120.0f);
  for (int query = 0; query < 300; ++query) {
    const float x = x_of(engine);
    const float y = y_of(engine);
    const float radius = radius_of(engine);
    const int min_level = query % 3 == 0 ? -1 : level_of(engine);
    const int max_level = query % 4 == 0 ? -1 : level_of(engine);
    std::vector<std::size_t> expected;
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (std::abs(points[i].x() - x) <= radius && std::abs(points[i].y() - y) <= radius &&
          (min_level < 0 || levels[i] >= min_level) && (max_level < 0 || levels[i] <= max_level)) {
        expected.push_back(i);
      }
    }
    EXPECT_EQ(grid.InArea(x, y, radius, min_level, max_level), expected)
        << "query " << query << " at (" << x << ", " << y << ") radius " << radius;
  }
  EXPECT_TRUE(FeatureGrid().InArea(10.0f, 10.0f, 5.0f).empty());
}

TEST(FeatureGrid, RejectsInconsistentInput) {
  const ImageBounds bounds{0.0f, 0.0f, 640.0f, 480.0f};
  const std::vector<Eigen::Vector2f> points = {{1.0f, 2.0f}};
  EXPECT_THROW(FeatureGrid(points, {}, bounds), Error);
  EXPECT_THROW(FeatureGrid(points, {0}, bounds, 0, 48), Error);
  EXPECT_THROW(FeatureGrid(points, {0}, ImageBounds{}), Error);
}

TEST(BestTwoMatches, AppliesTheRatioOnTheSameLevelOnly) {
  BestTwoMatches none;
  EXPECT_FALSE(none.Accept(100, 0.9f));

  BestTwoMatches single;
  single.Add(40, 7, 2);
  EXPECT_TRUE(single.Accept(50, 0.6f));
  EXPECT_FALSE(single.Accept(39, 0.6f));
  EXPECT_EQ(single.best_index, 7);

  BestTwoMatches ambiguous;
  ambiguous.Add(60, 1, 0);
  ambiguous.Add(30, 2, 0);  // becomes the best, 60 the second
  ambiguous.Add(45, 3, 0);  // replaces the second
  EXPECT_EQ(ambiguous.best_index, 2);
  EXPECT_EQ(ambiguous.best_distance, 30);
  EXPECT_EQ(ambiguous.second_distance, 45);
  EXPECT_TRUE(ambiguous.Accept(50, 0.7f));   // 30 < 0.7 * 45 = 31.5
  EXPECT_FALSE(ambiguous.Accept(50, 0.6f));  // 30 >= 27

  BestTwoMatches other_level;
  other_level.Add(30, 2, 0);
  other_level.Add(31, 3, 1);
  EXPECT_TRUE(other_level.Accept(50, 0.6f));
  EXPECT_EQ(other_level.second_level, 1);
}

TEST(RotationHistogram, FlagsMatchesAgainstTheDominantRotation) {
  RotationHistogram histogram;
  std::mt19937 engine(9);
  std::normal_distribution<float> noise(0.0f, 2.0f);
  std::uniform_real_distribution<float> anywhere(0.0f, 360.0f);
  std::vector<int> outliers;
  int id = 0;
  for (int i = 0; i < 200; ++i) {
    const float angle = anywhere(engine);
    // The second image is rotated by -30 degrees: angle_a - angle_b = 30.
    histogram.Add(angle, std::fmod(angle - 30.0f + noise(engine) + 360.0f, 360.0f), id++);
  }
  for (int i = 0; i < 15; ++i) {
    // Far from 30 degrees, each alone in its bin (< 10 % of the top bin).
    const float difference = 120.0f + 12.0f * static_cast<float>(i);
    histogram.Add(200.0f, std::fmod(200.0f - difference + 360.0f, 360.0f), id);
    outliers.push_back(id++);
  }
  EXPECT_EQ(histogram.Inconsistent(), outliers);
  EXPECT_TRUE(RotationHistogram().Inconsistent().empty());
}

TEST(RotationHistogram, KeepsUpToThreeSizeableBins) {
  RotationHistogram histogram;
  int id = 0;
  auto add = [&](float difference, int count) {
    std::vector<int> ids;
    for (int i = 0; i < count; ++i) {
      histogram.Add(difference, 0.0f, id);
      ids.push_back(id++);
    }
    return ids;
  };
  add(0.0f, 100);                                   // the top bin
  add(359.0f, 20);                                  // same bin (-1 degree), across the wrap
  add(12.0f, 30);                                   // 2nd
  add(-12.0f, 15);                                  // 3rd (348 degrees)
  const std::vector<int> fourth = add(180.0f, 14);  // 4th: outside the three kept
  EXPECT_EQ(histogram.Inconsistent(), fourth);

  RotationHistogram lone_peak;
  for (int i = 0; i < 100; ++i) {
    lone_peak.Add(90.0f, 0.0f, i);
  }
  lone_peak.Add(0.0f, 0.0f, 100);  // 1 % of the top bin: dropped with the third
  lone_peak.Add(200.0f, 0.0f, 101);
  EXPECT_EQ(lone_peak.Inconsistent(), (std::vector<int>{100, 101}));
}

}  // namespace
}  // namespace rgbds::features

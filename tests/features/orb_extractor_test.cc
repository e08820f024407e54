#include "rgbds/features/orb_extractor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/features/feature_matching.h"
#include "test_images.h"

namespace rgbds::features {
namespace {

using testing::TexturedImage;
using testing::UnevenContrastImage;

struct Extraction {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
};

Extraction Extract(const cv::Mat& gray, const OrbExtractorOptions& options = {}) {
  OrbExtractor extractor(options);
  Extraction result;
  extractor.Extract(gray, &result.keypoints, &result.descriptors);
  return result;
}

// Occupied cells of an 8x8 grid over the image, and the coefficient of variation of the counts.
struct Spread {
  double occupied_fraction = 0.0;
  double count_variation = 0.0;
};

Spread SpreadOf(const std::vector<cv::KeyPoint>& keypoints, cv::Size image_size) {
  constexpr int kGrid = 8;
  std::vector<int> counts(kGrid * kGrid, 0);
  for (const cv::KeyPoint& keypoint : keypoints) {
    const int column =
        std::clamp(static_cast<int>(keypoint.pt.x * kGrid / image_size.width), 0, kGrid - 1);
    const int row =
        std::clamp(static_cast<int>(keypoint.pt.y * kGrid / image_size.height), 0, kGrid - 1);
    ++counts[row * kGrid + column];
  }
  Spread spread;
  double mean = 0.0;
  for (const int count : counts) {
    spread.occupied_fraction += count > 0 ? 1.0 : 0.0;
    mean += count;
  }
  spread.occupied_fraction /= counts.size();
  mean /= counts.size();
  double variance = 0.0;
  for (const int count : counts) {
    variance += (count - mean) * (count - mean);
  }
  spread.count_variation = std::sqrt(variance / counts.size()) / mean;
  return spread;
}

TEST(OrbExtractorOptions, CheckNamesTheFieldAndRange) {
  EXPECT_NO_THROW(OrbExtractorOptions{}.Check());
  auto expect_error = [](const OrbExtractorOptions& options, const std::string& field) {
    try {
      options.Check();
      ADD_FAILURE() << "no error for " << field;
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(field), std::string::npos) << error.what();
      EXPECT_NE(std::string(error.what()).find("expected"), std::string::npos) << error.what();
    }
  };
  OrbExtractorOptions options;
  options.n_features = 0;
  expect_error(options, "n_features is 0");
  options = {};
  options.scale_factor = 1.0;
  expect_error(options, "scale_factor is 1");
  options = {};
  options.n_levels = 0;
  expect_error(options, "n_levels is 0");
  options = {};
  options.ini_th_fast = 300;
  expect_error(options, "ini_th_fast is 300");
  options = {};
  options.min_th_fast = 25;
  expect_error(options, "min_th_fast is 25");
  options = {};
  options.n_levels = 0;
  EXPECT_THROW(OrbExtractor{options}, Error);
}

TEST(OrbExtractorOptions, FromSettingsCopiesEveryField) {
  OrbOptions orb;
  orb.n_features = 1500;
  orb.scale_factor = 1.3;
  orb.n_levels = 6;
  orb.ini_th_fast = 25;
  orb.min_th_fast = 9;
  const OrbExtractorOptions options = OrbExtractorOptions::FromSettings(orb);
  EXPECT_EQ(options.n_features, 1500);
  EXPECT_DOUBLE_EQ(options.scale_factor, 1.3);
  EXPECT_EQ(options.n_levels, 6);
  EXPECT_EQ(options.ini_th_fast, 25);
  EXPECT_EQ(options.min_th_fast, 9);
  orb.min_th_fast = 30;
  EXPECT_THROW(OrbExtractorOptions::FromSettings(orb), Error);
}

TEST(OrbExtractor, ScaleFactorsPerLevel) {
  OrbExtractorOptions options;
  options.scale_factor = 1.2;
  options.n_levels = 8;
  const OrbExtractor extractor(options);
  ASSERT_EQ(extractor.levels(), 8);
  ASSERT_EQ(extractor.scale_factors().size(), 8u);
  for (int level = 0; level < 8; ++level) {
    const float scale = static_cast<float>(std::pow(1.2, level));
    EXPECT_NEAR(extractor.scale_factors()[level], scale, 1e-5f * scale);
    EXPECT_NEAR(extractor.inverse_scale_factors()[level], 1.0f / scale, 1e-6f);
    EXPECT_NEAR(extractor.level_sigma2()[level], scale * scale, 1e-5f * scale * scale);
    EXPECT_NEAR(extractor.inverse_level_sigma2()[level], 1.0f / (scale * scale), 1e-6f);
  }
  EXPECT_EQ(extractor.scale_factors()[0], 1.0f);
}

TEST(OrbExtractor, TexturedImageGivesAboutTheRequestedCount) {
  const cv::Mat image = TexturedImage();
  const OrbExtractorOptions options;
  OrbExtractor extractor(options);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  extractor.Extract(image, &keypoints, &descriptors);
  EXPECT_GE(static_cast<int>(keypoints.size()), 950);
  EXPECT_LE(static_cast<int>(keypoints.size()), 1000 + 3 * options.n_levels);
  EXPECT_EQ(descriptors.rows, static_cast<int>(keypoints.size()));
  EXPECT_EQ(descriptors.cols, kOrbDescriptorBytes);
  EXPECT_EQ(descriptors.type(), CV_8U);

  ASSERT_EQ(extractor.pyramid().size(), 8u);
  EXPECT_EQ(extractor.pyramid()[0].size(), image.size());
  EXPECT_EQ(extractor.pyramid()[1].size(), cv::Size(533, 400));

  // Every level contributes, finer levels more.
  std::vector<int> per_level(8, 0);
  for (const cv::KeyPoint& keypoint : keypoints) {
    ++per_level[keypoint.octave];
  }
  for (int level = 0; level < 8; ++level) {
    EXPECT_GT(per_level[level], 0) << "level " << level;
  }
  EXPECT_GT(per_level[0], per_level[7]);
}

TEST(OrbExtractor, KeypointFieldsAreInRange) {
  const cv::Mat image = TexturedImage();
  OrbExtractor extractor(OrbExtractorOptions{});
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  extractor.Extract(image, &keypoints, &descriptors);
  ASSERT_FALSE(keypoints.empty());
  for (const cv::KeyPoint& keypoint : keypoints) {
    ASSERT_GE(keypoint.octave, 0);
    ASSERT_LT(keypoint.octave, 8);
    const float scale = extractor.scale_factors()[keypoint.octave];
    EXPECT_FLOAT_EQ(keypoint.size, 31.0f * scale);
    EXPECT_GE(keypoint.angle, 0.0f);
    EXPECT_LT(keypoint.angle, 360.0f);
    EXPECT_GE(keypoint.response, 7.0f);
    // Patches stay inside the image: keypoints are at least 19 level pixels from the edges.
    const float margin = 19.0f * scale - 1.0f;
    EXPECT_GE(keypoint.pt.x, margin);
    EXPECT_GE(keypoint.pt.y, margin);
    EXPECT_LE(keypoint.pt.x, image.cols - 1 - margin);
    EXPECT_LE(keypoint.pt.y, image.rows - 1 - margin);
  }
}

TEST(OrbExtractor, UntexturedOrTinyImagesGiveNoKeypoints) {
  OrbExtractor extractor(OrbExtractorOptions{});
  std::vector<cv::KeyPoint> keypoints(3);
  cv::Mat descriptors;
  for (const cv::Mat& image :
       {cv::Mat(480, 640, CV_8U, cv::Scalar(0)), cv::Mat(480, 640, CV_8U, cv::Scalar(128)),
        cv::Mat(12, 10, CV_8U, cv::Scalar(50))}) {
    extractor.Extract(image, &keypoints, &descriptors);
    EXPECT_TRUE(keypoints.empty());
    EXPECT_EQ(descriptors.rows, 0);
  }
  // A small textured image: only the levels with room inside the 19-px margins contribute
  // (60x50 and 50x42; level 2, 42x35, has none).
  extractor.Extract(TexturedImage(3, 1.0, 60, 50), &keypoints, &descriptors);
  EXPECT_FALSE(keypoints.empty());
  EXPECT_EQ(descriptors.rows, static_cast<int>(keypoints.size()));
  for (const cv::KeyPoint& keypoint : keypoints) {
    EXPECT_LE(keypoint.octave, 1);
  }
}

TEST(OrbExtractor, RejectsEmptyAndColourImages) {
  OrbExtractor extractor(OrbExtractorOptions{});
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  EXPECT_THROW(extractor.Extract(cv::Mat(), &keypoints, &descriptors), Error);
  try {
    extractor.Extract(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0)), &keypoints, &descriptors);
    ADD_FAILURE() << "no error for a colour image";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("CV_8UC3"), std::string::npos) << error.what();
  }
}

TEST(OrbExtractor, SameImageGivesIdenticalResults) {
  const cv::Mat image = TexturedImage();
  OrbExtractor extractor(OrbExtractorOptions{});
  Extraction first;
  Extraction second;
  extractor.Extract(image, &first.keypoints, &first.descriptors);
  // A different image in between must leave nothing behind in the reused buffers.
  extractor.Extract(TexturedImage(99), &second.keypoints, &second.descriptors);
  extractor.Extract(image, &second.keypoints, &second.descriptors);
  const Extraction fresh = Extract(image);
  for (const Extraction* other : {static_cast<const Extraction*>(&second), &fresh}) {
    ASSERT_EQ(other->keypoints.size(), first.keypoints.size());
    for (std::size_t i = 0; i < first.keypoints.size(); ++i) {
      EXPECT_EQ(other->keypoints[i].pt, first.keypoints[i].pt);
      EXPECT_EQ(other->keypoints[i].angle, first.keypoints[i].angle);
      EXPECT_EQ(other->keypoints[i].octave, first.keypoints[i].octave);
      EXPECT_EQ(other->keypoints[i].response, first.keypoints[i].response);
    }
    EXPECT_EQ(cv::norm(other->descriptors, first.descriptors, cv::NORM_HAMMING), 0.0);
  }
}

TEST(OrbExtractor, SpreadsKeypointsMoreEvenlyThanOpenCvOrb) {
  const cv::Mat textured = TexturedImage();
  const Spread ours_textured = SpreadOf(Extract(textured).keypoints, textured.size());
  EXPECT_GE(ours_textured.occupied_fraction, 0.95);

  // Where the contrast is uneven, cv::ORB's strongest-first selection crowds into the strong part.
  const cv::Mat uneven = UnevenContrastImage();
  const Extraction ours = Extract(uneven);
  std::vector<cv::KeyPoint> opencv_keypoints;
  cv::Mat opencv_descriptors;
  cv::ORB::create(1000, 1.2f, 8)
      ->detectAndCompute(uneven, cv::noArray(), opencv_keypoints, opencv_descriptors);
  const Spread ours_uneven = SpreadOf(ours.keypoints, uneven.size());
  const Spread opencv_uneven = SpreadOf(opencv_keypoints, uneven.size());
  EXPECT_GE(ours_uneven.occupied_fraction, 0.9);
  EXPECT_GT(ours_uneven.occupied_fraction, opencv_uneven.occupied_fraction);
  EXPECT_LT(ours_uneven.count_variation, opencv_uneven.count_variation);
}

TEST(OrbExtractor, RotatingTheImageRotatesAnglesAndKeepsDescriptors) {
  const cv::Mat image = TexturedImage();
  cv::Mat rotated;
  // Clockwise on screen: pixel (x, y) goes to (rows - 1 - y, x) and directions gain +90 degrees
  // in the image's y-down frame.
  cv::rotate(image, rotated, cv::ROTATE_90_CLOCKWISE);
  const Extraction original = Extract(image);
  const Extraction turned = Extract(rotated);

  std::vector<int> distances;
  int angle_errors = 0;
  for (std::size_t i = 0; i < original.keypoints.size(); ++i) {
    const cv::KeyPoint& keypoint = original.keypoints[i];
    const cv::Point2f expected(static_cast<float>(image.rows - 1) - keypoint.pt.y, keypoint.pt.x);
    for (std::size_t j = 0; j < turned.keypoints.size(); ++j) {
      const cv::KeyPoint& candidate = turned.keypoints[j];
      if (candidate.octave != keypoint.octave || cv::norm(candidate.pt - expected) > 1.0) {
        continue;
      }
      distances.push_back(HammingDistance(original.descriptors, static_cast<int>(i),
                                          turned.descriptors, static_cast<int>(j)));
      const float difference = std::fmod(candidate.angle - keypoint.angle + 360.0f, 360.0f);
      if (std::abs(difference - 90.0f) > 3.0f) {
        ++angle_errors;
      }
      break;
    }
  }
  // The quad tree is not rotation-equivariant, so only part of the keypoints recur.
  ASSERT_GE(distances.size(), 300u);
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  EXPECT_LT(distances[distances.size() / 2], 40);
  EXPECT_LT(angle_errors, static_cast<int>(distances.size() / 20));
}

// Ratio-test brute-force matches from a to b (distance <= kHammingThresholdLow, ratio 0.8).
std::vector<cv::DMatch> RatioMatches(const Extraction& a, const Extraction& b) {
  std::vector<cv::DMatch> matches;
  for (int i = 0; i < a.descriptors.rows; ++i) {
    BestTwoMatches best;
    for (int j = 0; j < b.descriptors.rows; ++j) {
      best.Add(HammingDistance(a.descriptors, i, b.descriptors, j), j, 0);
    }
    if (best.Accept(kHammingThresholdLow, 0.8f)) {
      matches.emplace_back(i, best.best_index, static_cast<float>(best.best_distance));
    }
  }
  return matches;
}

TEST(OrbExtractor, ConsecutiveTumFramesMatch) {
  const std::filesystem::path folder = std::filesystem::path(RGBDS_SHARED_DATA) / "tum_fr1_rpy_250";
  std::ifstream list(folder / "rgb.txt");
  if (!list) {
    GTEST_SKIP() << "no TUM frames at " << folder << " (shared data absent)";
  }
  std::vector<std::string> files;
  std::string line;
  while (std::getline(list, line) && files.size() < 2) {
    if (line.empty() || line[0] == '#') {
      continue;
    }
    std::istringstream fields(line);
    std::string timestamp;
    std::string file;
    fields >> timestamp >> file;
    files.push_back(file);
  }
  ASSERT_EQ(files.size(), 2u);
  const cv::Mat first = cv::imread((folder / files[0]).string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat second = cv::imread((folder / files[1]).string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(first.empty()) << files[0];
  ASSERT_FALSE(second.empty()) << files[1];

  const Extraction a = Extract(first);
  const Extraction b = Extract(second);
  EXPECT_GE(a.keypoints.size(), 900u);
  const std::vector<cv::DMatch> matches = RatioMatches(a, b);
  EXPECT_GE(matches.size(), 150u);
  // The camera turns fast here (about 40 px between these two frames), but 30 ms apart the motion
  // is nearly a translation of the image: right matches agree with the median displacement.
  std::vector<float> dx;
  std::vector<float> dy;
  for (const cv::DMatch& match : matches) {
    dx.push_back(b.keypoints[match.trainIdx].pt.x - a.keypoints[match.queryIdx].pt.x);
    dy.push_back(b.keypoints[match.trainIdx].pt.y - a.keypoints[match.queryIdx].pt.y);
  }
  ASSERT_FALSE(matches.empty());
  std::nth_element(dx.begin(), dx.begin() + dx.size() / 2, dx.end());
  std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
  const cv::Point2f median_displacement(dx[dx.size() / 2], dy[dy.size() / 2]);
  int consistent = 0;
  for (const cv::DMatch& match : matches) {
    const cv::Point2f displacement =
        b.keypoints[match.trainIdx].pt - a.keypoints[match.queryIdx].pt;
    consistent += cv::norm(displacement - median_displacement) < 15.0 ? 1 : 0;
  }
  EXPECT_GE(consistent, static_cast<int>(0.7 * matches.size()));
}

}  // namespace
}  // namespace rgbds::features

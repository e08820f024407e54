#include "rgbds/gaussian/image_pyramid.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

PinholeCamera MakeCamera(int width, int height) {
  return PinholeCamera(width, height, 0.8 * width, 0.9 * width, 0.5 * width - 0.3,
                       0.5 * height + 0.7);
}

// A three-channel float image whose channel c holds values(y, x) + c.
cv::Mat ColourImage(int width, int height, const std::function<float(int, int)>& values) {
  cv::Mat image(height, width, CV_32FC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float v = values(y, x);
      image.at<cv::Vec3f>(y, x) = cv::Vec3f(v, v + 1.0f, v + 2.0f);
    }
  }
  return image;
}

TEST(ImagePyramidTest, LevelSizesFollowCameraPyramidLevel) {
  for (const auto& [width, height] : {std::pair{640, 480}, std::pair{5, 3}, std::pair{13, 7},
                                      std::pair{1, 2}, std::pair{641, 479}}) {
    const PinholeCamera camera = MakeCamera(width, height);
    ImagePyramidInput input;
    input.rgb = cv::Mat(height, width, CV_8UC3, cv::Scalar(10, 20, 30));
    input.depth = cv::Mat(height, width, CV_32FC1, cv::Scalar(1.0));
    input.semantic_rgb = input.rgb.clone();
    input.semantic_ids = cv::Mat(height, width, CV_16UC1, cv::Scalar(3));
    ImagePyramidOptions options;
    options.levels = 4;
    const ImagePyramid pyramid = ImagePyramid::Build(camera, input, options);
    ASSERT_EQ(pyramid.levels(), 4);
    for (int l = 0; l < 4; ++l) {
      const ImagePyramidLevel& level = pyramid.level(l);
      const int expected_width = std::max(1L, std::lround(width * std::pow(0.5, l)));
      const int expected_height = std::max(1L, std::lround(height * std::pow(0.5, l)));
      EXPECT_EQ(level.camera.width(), expected_width) << width << "x" << height << " level " << l;
      EXPECT_EQ(level.camera.height(), expected_height);
      EXPECT_EQ(level.camera.fx(), camera.PyramidLevel(l).fx());
      EXPECT_EQ(level.camera.cx(), camera.PyramidLevel(l).cx());
      for (const FloatImage* image : {&level.rgb, &level.depth, &level.semantic}) {
        EXPECT_EQ(image->width, expected_width);
        EXPECT_EQ(image->height, expected_height);
      }
      EXPECT_EQ(level.semantic_ids.cols, expected_width);
      EXPECT_EQ(level.semantic_ids.rows, expected_height);
      // Constant images stay constant through exact area weights.
      EXPECT_NEAR(level.rgb.at(2, expected_height - 1, expected_width - 1), 30.0f / 255.0f, 1e-6);
      EXPECT_NEAR(level.depth.at(0, 0, 0), 1.0f, 1e-6);
      EXPECT_EQ(level.semantic_ids.at<std::uint16_t>(0, 0), 3);
    }
  }
}

TEST(ImagePyramidTest, EightBitColourIsScaledAndKeepsChannelOrder) {
  ImagePyramidInput input;
  input.rgb = cv::Mat(1, 2, CV_8UC3);
  input.rgb.at<cv::Vec3b>(0, 0) = cv::Vec3b(255, 51, 0);
  input.rgb.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 102, 255);
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(2, 1), input, {1});
  const FloatImage& rgb = pyramid.level(0).rgb;
  EXPECT_FLOAT_EQ(rgb.at(0, 0, 0), 1.0f);
  EXPECT_FLOAT_EQ(rgb.at(1, 0, 0), 0.2f);
  EXPECT_FLOAT_EQ(rgb.at(2, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(rgb.at(1, 0, 1), 0.4f);
  EXPECT_FLOAT_EQ(rgb.at(2, 0, 1), 1.0f);
  EXPECT_TRUE(pyramid.level(0).depth.empty());
  EXPECT_TRUE(pyramid.level(0).semantic.empty());
  EXPECT_TRUE(pyramid.level(0).semantic_ids.empty());
}

TEST(ImagePyramidTest, EvenSizesAverageTwoByTwoBlocks) {
  // 4 x 4 values by hand; level 1 = means of the 2 x 2 blocks, level 2 = mean of all.
  const float values[4][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {8, 9, 10, 11}, {12, 13, 14, 15}};
  ImagePyramidInput input;
  input.rgb = ColourImage(4, 4, [&](int y, int x) { return values[y][x] / 16.0f; });
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(4, 4), input, {3});
  const FloatImage& level1 = pyramid.level(1).rgb;
  EXPECT_NEAR(level1.at(0, 0, 0), (0 + 1 + 4 + 5) / 4.0 / 16.0, 1e-7);
  EXPECT_NEAR(level1.at(0, 0, 1), (2 + 3 + 6 + 7) / 4.0 / 16.0, 1e-7);
  EXPECT_NEAR(level1.at(0, 1, 0), (8 + 9 + 12 + 13) / 4.0 / 16.0, 1e-7);
  EXPECT_NEAR(level1.at(1, 1, 1), (10 + 11 + 14 + 15) / 4.0 / 16.0 + 1.0, 1e-6);
  EXPECT_NEAR(pyramid.level(2).rgb.at(0, 0, 0), 7.5 / 16.0, 1e-7);
}

TEST(ImagePyramidTest, EvenLevelsAreTwoByTwoAveragesOfThePreviousLevel) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> value(0.0f, 1.0f);
  ImagePyramidInput input;
  input.rgb = ColourImage(24, 16, [&](int, int) { return value(rng); });
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(24, 16), input, {4});
  for (int l = 1; l < 4; ++l) {
    const FloatImage& previous = pyramid.level(l - 1).rgb;
    const FloatImage& current = pyramid.level(l).rgb;
    ASSERT_EQ(current.width * 2, previous.width);
    for (int c = 0; c < 3; ++c) {
      for (int y = 0; y < current.height; ++y) {
        for (int x = 0; x < current.width; ++x) {
          const double mean =
              (previous.at(c, 2 * y, 2 * x) + previous.at(c, 2 * y, 2 * x + 1) +
               previous.at(c, 2 * y + 1, 2 * x) + previous.at(c, 2 * y + 1, 2 * x + 1)) /
              4.0;
          EXPECT_NEAR(current.at(c, y, x), mean, 1e-5) << "level " << l;
        }
      }
    }
  }
}

TEST(ImagePyramidTest, OddSizesUseAreaWeights) {
  // 5 x 3 -> 3 x 2 (lround(2.5), lround(1.5)). Columns: output i covers [5i/3, 5(i+1)/3), so
  // the weights of input columns 0..4 are (1, 2/3)/(5/3), (1/3, 1, 1/3)/(5/3), (2/3, 1)/(5/3).
  // Rows: output j covers [1.5 j, 1.5 (j+1)): (1, 1/2)/1.5 and (1/2, 1)/1.5.
  const double column_weights[3][5] = {
      {0.6, 0.4, 0, 0, 0}, {0, 0.2, 0.6, 0.2, 0}, {0, 0, 0, 0.4, 0.6}};
  const double row_weights[2][3] = {{2.0 / 3, 1.0 / 3, 0}, {0, 1.0 / 3, 2.0 / 3}};
  std::mt19937 rng(12);
  std::uniform_real_distribution<float> value(0.0f, 1.0f);
  ImagePyramidInput input;
  input.rgb = ColourImage(5, 3, [&](int, int) { return value(rng); });
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(5, 3), input, {3});
  const FloatImage& level1 = pyramid.level(1).rgb;
  ASSERT_EQ(level1.width, 3);
  ASSERT_EQ(level1.height, 2);
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 3; ++i) {
      double expected = 0.0;
      for (int y = 0; y < 3; ++y) {
        for (int x = 0; x < 5; ++x) {
          expected += row_weights[j][y] * column_weights[i][x] * input.rgb.at<cv::Vec3f>(y, x)[0];
        }
      }
      EXPECT_NEAR(level1.at(0, j, i), expected, 1e-6) << i << "," << j;
    }
  }
  // Level 2 is lround(1.25) x lround(0.75) = 1 x 1 (not the 2 x 1 that halving 3 x 2 would
  // give): the mean of the whole image.
  const FloatImage& level2 = pyramid.level(2).rgb;
  ASSERT_EQ(level2.width, 1);
  ASSERT_EQ(level2.height, 1);
  EXPECT_NEAR(level2.at(0, 0, 0), cv::mean(input.rgb)[0], 1e-6);
}

TEST(ImagePyramidTest, ResamplingFollowsThePixelCentreConvention) {
  // A linear ramp sampled at level-0 pixel centres: the area mean over a level-l footprint is
  // the ramp at the footprint's centre, so level-l pixel (u, v) must read the ramp at
  // ((u + 0.5) 2^l - 0.5, (v + 0.5) 2^l - 0.5), the mapping PinholeCamera::PyramidLevel uses.
  const auto ramp = [](double u, double v) { return 0.01 * u + 0.02 * v + 0.1; };
  ImagePyramidInput input;
  input.rgb = ColourImage(32, 16, [&](int y, int x) { return static_cast<float>(ramp(x, y)); });
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(32, 16), input, {4});
  for (int l = 1; l < 4; ++l) {
    const FloatImage& rgb = pyramid.level(l).rgb;
    const double scale = std::pow(2.0, l);
    for (int v = 0; v < rgb.height; ++v) {
      for (int u = 0; u < rgb.width; ++u) {
        EXPECT_NEAR(rgb.at(0, v, u), ramp((u + 0.5) * scale - 0.5, (v + 0.5) * scale - 0.5), 1e-6);
      }
    }
  }
}

TEST(ImagePyramidTest, IntrinsicsAgreeWithThePixelCentreMapping) {
  const Eigen::Vector3d p_cam(0.31, -0.22, 2.7);
  for (const auto& [width, height] : {std::pair{640, 480}, std::pair{645, 483}}) {
    const PinholeCamera camera = MakeCamera(width, height);
    ImagePyramidInput input;
    input.rgb = cv::Mat(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
    const ImagePyramid pyramid = ImagePyramid::Build(camera, input, {3});
    const Eigen::Vector2d pixel0 = camera.Project(p_cam);
    for (int l = 0; l < 3; ++l) {
      const PinholeCamera& level_camera = pyramid.level(l).camera;
      const double sx = static_cast<double>(level_camera.width()) / width;
      const double sy = static_cast<double>(level_camera.height()) / height;
      const Eigen::Vector2d pixel = level_camera.Project(p_cam);
      EXPECT_NEAR(pixel.x(), sx * (pixel0.x() + 0.5) - 0.5, 1e-9);
      EXPECT_NEAR(pixel.y(), sy * (pixel0.y() + 0.5) - 0.5, 1e-9);
      if (width % 4 == 0 && height % 4 == 0) {
        // Exact halving: u_0 = (u_l + 0.5) 2^l - 0.5.
        EXPECT_NEAR((pixel.x() + 0.5) * std::pow(2.0, l) - 0.5, pixel0.x(), 1e-9);
        EXPECT_NEAR((pixel.y() + 0.5) * std::pow(2.0, l) - 0.5, pixel0.y(), 1e-9);
      }
    }
  }
}

TEST(ImagePyramidTest, DepthAveragesValidPixelsOnly) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Three 2 x 2 blocks: one valid pixel (2.5), none valid, two valid (1 and 2).
  const float depth[2][6] = {{0.0f, 2.5f, 0.0f, nan, 1.0f, 0.0f},
                             {-1.0f, nan, 0.0f, 0.0f, 2.0f, 0.0f}};
  ImagePyramidInput input;
  input.rgb = cv::Mat(2, 6, CV_8UC3, cv::Scalar(0, 0, 0));
  input.depth = cv::Mat(2, 6, CV_32FC1);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 6; ++x) input.depth.at<float>(y, x) = depth[y][x];
  }
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(6, 2), input, {2});
  const FloatImage& level0 = pyramid.level(0).depth;
  EXPECT_EQ(level0.at(0, 0, 3), 0.0f);  // NaN becomes the one "no depth" value
  EXPECT_EQ(level0.at(0, 1, 0), 0.0f);  // so does a negative depth
  const FloatImage& level1 = pyramid.level(1).depth;
  ASSERT_EQ(level1.width, 3);
  ASSERT_EQ(level1.height, 1);
  EXPECT_FLOAT_EQ(level1.at(0, 0, 0), 2.5f);
  EXPECT_EQ(level1.at(0, 0, 1), 0.0f);
  EXPECT_FLOAT_EQ(level1.at(0, 0, 2), 1.5f);
}

TEST(ImagePyramidTest, ClassIdsTakeTheMajority) {
  // 2 x 2 blocks: {3, 3, 5, 5} is a tie (-> 3, the smaller id), {7, 2, 7, 9} -> 7.
  const std::uint16_t ids[2][4] = {{3, 5, 7, 2}, {5, 3, 9, 7}};
  ImagePyramidInput input;
  input.rgb = cv::Mat(2, 4, CV_8UC3, cv::Scalar(0, 0, 0));
  input.semantic_ids = cv::Mat(2, 4, CV_16UC1);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 4; ++x) input.semantic_ids.at<std::uint16_t>(y, x) = ids[y][x];
  }
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(4, 2), input, {2});
  const cv::Mat& level1 = pyramid.level(1).semantic_ids;
  ASSERT_EQ(level1.type(), CV_16UC1);
  EXPECT_EQ(level1.at<std::uint16_t>(0, 0), 3);
  EXPECT_EQ(level1.at<std::uint16_t>(0, 1), 7);
}

TEST(ImagePyramidTest, ClassIdsOfOddSizesVoteByArea) {
  // 3 x 1 -> 2 x 1: output 0 covers column 0 fully and half of column 1, output 1 half of column
  // 1 and column 2, so the ids of the outer columns win.
  ImagePyramidInput input;
  input.rgb = cv::Mat(1, 3, CV_8UC3, cv::Scalar(0, 0, 0));
  input.semantic_ids = (cv::Mat_<std::uint16_t>(1, 3) << 4, 9, 6);
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(3, 1), input, {2});
  const cv::Mat& level1 = pyramid.level(1).semantic_ids;
  ASSERT_EQ(level1.cols, 2);
  EXPECT_EQ(level1.at<std::uint16_t>(0, 0), 4);
  EXPECT_EQ(level1.at<std::uint16_t>(0, 1), 6);
}

TEST(ImagePyramidTest, SemanticColourIsAveraged) {
  ImagePyramidInput input;
  input.rgb = cv::Mat(2, 2, CV_8UC3, cv::Scalar(0, 0, 0));
  input.semantic_rgb = (cv::Mat_<cv::Vec3b>(2, 2) << cv::Vec3b(255, 0, 0), cv::Vec3b(255, 0, 0),
                        cv::Vec3b(0, 0, 255), cv::Vec3b(0, 0, 255));
  const ImagePyramid pyramid = ImagePyramid::Build(MakeCamera(2, 2), input, {2});
  const FloatImage& semantic = pyramid.level(1).semantic;
  EXPECT_FLOAT_EQ(semantic.at(0, 0, 0), 0.5f);
  EXPECT_FLOAT_EQ(semantic.at(1, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(semantic.at(2, 0, 0), 0.5f);
}

TEST(ImagePyramidTest, RebuildReplacesEveryImage) {
  const PinholeCamera camera = MakeCamera(8, 6);
  ImagePyramidInput full;
  full.rgb = cv::Mat(6, 8, CV_8UC3, cv::Scalar(255, 0, 0));
  full.depth = cv::Mat(6, 8, CV_32FC1, cv::Scalar(2.0));
  full.semantic_rgb = full.rgb.clone();
  full.semantic_ids = cv::Mat(6, 8, CV_16UC1, cv::Scalar(4));
  ImagePyramid pyramid = ImagePyramid::Build(camera, full, {3});
  ImagePyramidInput colour_only;
  colour_only.rgb = cv::Mat(6, 8, CV_8UC3, cv::Scalar(0, 0, 255));
  pyramid.Rebuild(camera, colour_only, {2});
  ASSERT_EQ(pyramid.levels(), 2);
  for (int l = 0; l < 2; ++l) {
    EXPECT_FLOAT_EQ(pyramid.level(l).rgb.at(2, 0, 0), 1.0f);
    EXPECT_TRUE(pyramid.level(l).depth.empty());
    EXPECT_TRUE(pyramid.level(l).semantic.empty());
    EXPECT_TRUE(pyramid.level(l).semantic_ids.empty());
  }
  // A rejected input leaves the pyramid as it was.
  ImagePyramidInput bad = colour_only;
  bad.semantic_rgb = cv::Mat(6, 8, CV_16UC3);
  EXPECT_THROW(pyramid.Rebuild(camera, bad, {3}), Error);
  EXPECT_EQ(pyramid.levels(), 2);
}

TEST(ImagePyramidTest, RejectsBadInput) {
  const PinholeCamera camera = MakeCamera(8, 6);
  ImagePyramidInput input;
  EXPECT_THROW(ImagePyramid::Build(camera, input), Error);  // no rgb
  input.rgb = cv::Mat(6, 8, CV_8UC3, cv::Scalar(0, 0, 0));
  input.depth = cv::Mat(6, 7, CV_32FC1, cv::Scalar(1));
  EXPECT_THROW(ImagePyramid::Build(camera, input), Error);  // size
  input.depth = cv::Mat(6, 8, CV_16UC1, cv::Scalar(1));
  EXPECT_THROW(ImagePyramid::Build(camera, input), Error);  // type
  input.depth = cv::Mat();
  EXPECT_THROW(ImagePyramid::Build(camera, input, {0}), Error);
  const ImagePyramid pyramid = ImagePyramid::Build(camera, input, {2});
  EXPECT_THROW(pyramid.level(2), Error);
}

// A coarse pixel is valid only where its whole footprint is: one invalid level-0 pixel takes
// its level-1 and level-2 parents out.
TEST(ImagePyramidTest, MaskKeepsOnlyFullyValidFootprints) {
  const PinholeCamera camera = MakeCamera(16, 8);
  ImagePyramidInput input;
  input.rgb = ColourImage(16, 8, [](int, int) { return 0.5f; });
  input.mask = cv::Mat(8, 16, CV_8UC1, cv::Scalar(255));
  input.mask.at<std::uint8_t>(5, 2) = 0;
  const ImagePyramid pyramid = ImagePyramid::Build(camera, input);
  const FloatImage& level0 = pyramid.level(0).mask;
  ASSERT_EQ(level0.width, 16);
  EXPECT_EQ(level0.at(0, 5, 2), 0.0f);
  EXPECT_EQ(level0.at(0, 5, 3), 1.0f);
  const FloatImage& level1 = pyramid.level(1).mask;
  ASSERT_EQ(level1.width, 8);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 8; ++x) EXPECT_EQ(level1.at(0, y, x), (y == 2 && x == 1) ? 0.0f : 1.0f);
  }
  const FloatImage& level2 = pyramid.level(2).mask;
  ASSERT_EQ(level2.width, 4);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 4; ++x) EXPECT_EQ(level2.at(0, y, x), (y == 1 && x == 0) ? 0.0f : 1.0f);
  }
  // No input mask: no mask at any level.
  input.mask.release();
  EXPECT_TRUE(ImagePyramid::Build(camera, input).level(1).mask.empty());
  // A mask of another type is refused.
  input.mask = cv::Mat(8, 16, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THROW(ImagePyramid::Build(camera, input), Error);
}

}  // namespace
}  // namespace rgbds

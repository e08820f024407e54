#include "rgbds/eval/image_metrics.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "random_image.h"

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

using test::RandomImage;

// `image` plus uniform noise in [-amplitude, amplitude], saturated to 0..255.
cv::Mat NoisyCopy(const cv::Mat& image, int amplitude, std::uint64_t seed) {
  cv::Mat noise(image.size(), CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, -amplitude, amplitude + 1);
  cv::Mat noisy;
  cv::Mat widened;
  image.convertTo(widened, CV_16SC3);
  cv::Mat sum = widened + noise;
  sum.convertTo(noisy, CV_8UC3);
  return noisy;
}

// ---------------------------------------------------------------------------------------------
// PSNR

TEST(Psnr, UniformErrorGivesTenLog10OfOneOverErrorSquared) {
  const cv::Mat reference(24, 32, CV_8UC3, cv::Scalar(100, 100, 100));
  const cv::Mat rendered(24, 32, CV_8UC3, cv::Scalar(110, 110, 110));
  const PsnrResult result = ComputePsnr(rendered, reference);
  const double error = 10.0 / 255.0;  // on [0, 1]
  EXPECT_NEAR(result.mse, error * error, 1e-15);
  EXPECT_NEAR(result.psnr_db, 10.0 * std::log10(1.0 / (error * error)), 1e-10);
  EXPECT_NEAR(result.psnr_db, 20.0 * std::log10(25.5), 1e-10);  // 28.13 dB
  EXPECT_EQ(result.pixel_count, 32u * 24u);
}

TEST(Psnr, PerChannelErrorsGiveBothTheImagePsnrAndTheMeanOfChannelPsnrs) {
  // Errors of 10, 20 and 5 levels in the three channels.
  const cv::Mat reference(8, 8, CV_8UC3, cv::Scalar(50, 60, 70));
  const cv::Mat rendered(8, 8, CV_8UC3, cv::Scalar(60, 40, 75));
  const PsnrResult result = ComputePsnr(rendered, reference);
  const double scale = 255.0 * 255.0;
  EXPECT_NEAR(result.channel_mse[0], 100.0 / scale, 1e-15);
  EXPECT_NEAR(result.channel_mse[1], 400.0 / scale, 1e-15);
  EXPECT_NEAR(result.channel_mse[2], 25.0 / scale, 1e-15);
  EXPECT_NEAR(result.mse, (100.0 + 400.0 + 25.0) / 3.0 / scale, 1e-15);
  EXPECT_NEAR(result.psnr_db, 10.0 * std::log10(3.0 * scale / 525.0), 1e-10);
  const double channel_mean = (10.0 * std::log10(scale / 100.0) + 10.0 * std::log10(scale / 400.0) +
                               10.0 * std::log10(scale / 25.0)) /
                              3.0;
  EXPECT_NEAR(result.mean_channel_psnr_db, channel_mean, 1e-10);
  EXPECT_GT(result.mean_channel_psnr_db, result.psnr_db);
}

TEST(Psnr, FloatImagesAreTakenOnTheUnitScaleAndMayBeMixedWithEightBit) {
  const cv::Mat quarter(6, 5, CV_32FC3, cv::Scalar(0.25, 0.25, 0.25));
  const cv::Mat half(6, 5, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  EXPECT_NEAR(ComputePsnr(quarter, half).psnr_db, 10.0 * std::log10(16.0), 1e-12);

  const cv::Mat white_float(6, 5, CV_32FC3, cv::Scalar(1.0, 1.0, 1.0));
  const cv::Mat white_bytes(6, 5, CV_8UC3, cv::Scalar(255, 255, 255));
  EXPECT_EQ(ComputePsnr(white_float, white_bytes).mse, 0.0);
}

TEST(Psnr, IdenticalImagesGivePositiveInfinity) {
  const cv::Mat image = RandomImage(16, 12, 1);
  const PsnrResult result = ComputePsnr(image, image.clone());
  EXPECT_EQ(result.mse, 0.0);
  EXPECT_TRUE(std::isinf(result.psnr_db) && result.psnr_db > 0.0);
  EXPECT_TRUE(std::isinf(PsnrFromMse(0.0)));
}

TEST(Psnr, MaskedPixelsAreLeftOutOfTheMean) {
  // The left half has an error of 20 levels, the right half is wildly wrong but masked out.
  cv::Mat reference(10, 20, CV_8UC3, cv::Scalar(80, 90, 100));
  cv::Mat rendered = reference.clone();
  rendered(cv::Rect(0, 0, 10, 10)).setTo(cv::Scalar(100, 110, 120));
  rendered(cv::Rect(10, 0, 10, 10)).setTo(cv::Scalar(255, 0, 255));
  cv::Mat mask(10, 20, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(0, 0, 10, 10)).setTo(7);  // any non-zero value selects

  const PsnrResult masked = ComputePsnr(rendered, reference, mask);
  const double error = 20.0 / 255.0;
  EXPECT_EQ(masked.pixel_count, 100u);
  EXPECT_NEAR(masked.mse, error * error, 1e-15);
  EXPECT_NEAR(masked.psnr_db, 10.0 * std::log10(1.0 / (error * error)), 1e-10);
  EXPECT_LT(ComputePsnr(rendered, reference).psnr_db, masked.psnr_db - 5.0);

  const PsnrResult nothing = ComputePsnr(rendered, reference, cv::Mat::zeros(10, 20, CV_8UC1));
  EXPECT_EQ(nothing.pixel_count, 0u);
  EXPECT_TRUE(std::isnan(nothing.psnr_db));
}

TEST(Psnr, RejectsDifferentSizesAndUnsupportedTypes) {
  const cv::Mat reference(480, 640, CV_8UC3, cv::Scalar::all(0));
  EXPECT_EQ(ErrorMessage([&] { ComputePsnr(cv::Mat(240, 320, CV_8UC3), reference); }),
            "rendered image is 320x240, expected 640x480 like the reference");
  EXPECT_NE(ErrorMessage([&] {
              ComputePsnr(cv::Mat(480, 640, CV_8UC1), reference);
            }).find("rendered image is 8-bit single-channel, expected 8-bit 3-channel"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              ComputePsnr(reference, reference, cv::Mat(48, 64, CV_8UC1));
            }).find("PSNR mask is 64x48, expected 640x480"),
            std::string::npos);
  cv::Mat with_nan(4, 4, CV_32FC3, cv::Scalar::all(0.5));
  with_nan.at<cv::Vec3f>(1, 2)[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(ErrorMessage([&] {
              ComputePsnr(with_nan, cv::Mat(4, 4, CV_32FC3, cv::Scalar::all(0)));
            }).find("NaN"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// SSIM

// Normalised 11x11 Gaussian weights (sigma 1.5) written as a 2-D table directly from the
// definition, independent of the separable filter of the library.
struct Window2d {
  static constexpr int kRadius = 5;
  double weight[2 * kRadius + 1][2 * kRadius + 1];
  Window2d() {
    double sum = 0.0;
    for (int dy = -kRadius; dy <= kRadius; ++dy) {
      for (int dx = -kRadius; dx <= kRadius; ++dx) {
        const double w = std::exp(-(dx * dx + dy * dy) / (2.0 * 1.5 * 1.5));
        weight[dy + kRadius][dx + kRadius] = w;
        sum += w;
      }
    }
    for (auto& row : weight) {
      for (double& w : row) w /= sum;
    }
  }
};

constexpr double kC1 = 0.01 * 0.01;
constexpr double kC2 = 0.03 * 0.03;

// Brute-force mean SSIM: for every evaluated pixel, weighted means and centred (population)
// second moments over the 11x11 window by direct loops, values outside the image read as 0.
// kValid evaluates the pixels whose window is inside the image, kZeroPadded all pixels.
double BruteForceSsim(const cv::Mat& rendered, const cv::Mat& reference, SsimBorder border) {
  static const Window2d window;
  constexpr int r = Window2d::kRadius;
  const int margin = border == SsimBorder::kValid ? r : 0;
  const auto value = [](const cv::Mat& image, int row, int col, int channel) {
    if (row < 0 || col < 0 || row >= image.rows || col >= image.cols) return 0.0;
    return image.at<cv::Vec3b>(row, col)[channel] / 255.0;
  };
  double channel_sum = 0.0;
  for (int c = 0; c < 3; ++c) {
    double map_sum = 0.0;
    int map_count = 0;
    for (int y = margin; y < reference.rows - margin; ++y) {
      for (int x = margin; x < reference.cols - margin; ++x) {
        double mean_x = 0.0, mean_y = 0.0;
        for (int dy = -r; dy <= r; ++dy) {
          for (int dx = -r; dx <= r; ++dx) {
            mean_x += window.weight[dy + r][dx + r] * value(rendered, y + dy, x + dx, c);
            mean_y += window.weight[dy + r][dx + r] * value(reference, y + dy, x + dx, c);
          }
        }
        double var_x = 0.0, var_y = 0.0, cov = 0.0;
        for (int dy = -r; dy <= r; ++dy) {
          for (int dx = -r; dx <= r; ++dx) {
            const double w = window.weight[dy + r][dx + r];
            const double ex = value(rendered, y + dy, x + dx, c) - mean_x;
            const double ey = value(reference, y + dy, x + dx, c) - mean_y;
            var_x += w * ex * ex;
            var_y += w * ey * ey;
            cov += w * ex * ey;
          }
        }
        map_sum += (2 * mean_x * mean_y + kC1) * (2 * cov + kC2) /
                   ((mean_x * mean_x + mean_y * mean_y + kC1) * (var_x + var_y + kC2));
        ++map_count;
      }
    }
    channel_sum += map_sum / map_count;
  }
  return channel_sum / 3.0;
}

SsimOptions WithBorder(SsimBorder border) {
  SsimOptions options;
  options.border = border;
  return options;
}

TEST(Ssim, IdenticalImagesGiveOne) {
  const cv::Mat image = RandomImage(40, 30, 2);
  EXPECT_NEAR(ComputeSsim(image, image.clone(), WithBorder(SsimBorder::kValid)), 1.0, 1e-14);
  EXPECT_NEAR(ComputeSsim(image, image.clone(), WithBorder(SsimBorder::kZeroPadded)), 1.0, 1e-14);
}

TEST(Ssim, ConstantImagesOverTheValidRegionGiveTheLuminanceTerm) {
  // No variance: SSIM = (2ab + C1) / (a^2 + b^2 + C1) at every pixel of the valid region.
  const double a = 0.25, b = 0.625;  // exact in float
  const cv::Mat first(20, 17, CV_32FC3, cv::Scalar::all(a));
  const cv::Mat second(20, 17, CV_32FC3, cv::Scalar::all(b));
  EXPECT_NEAR(ComputeSsim(first, second), (2 * a * b + kC1) / (a * a + b * b + kC1), 1e-12);

  const double a8 = 64.0 / 255.0, b8 = 192.0 / 255.0;
  const cv::Mat first8(11, 11, CV_8UC3, cv::Scalar::all(64));  // the smallest valid image
  const cv::Mat second8(11, 11, CV_8UC3, cv::Scalar::all(192));
  EXPECT_NEAR(ComputeSsim(first8, second8), (2 * a8 * b8 + kC1) / (a8 * a8 + b8 * b8 + kC1), 1e-12);
}

TEST(Ssim, ConstantImagesWithZeroPaddingMatchTheClosedFormOfThePaddedStatistics) {
  // With zero padding, pixel p sees the constant a with total weight W(p) (the window weights
  // that fall inside the image) and 0 elsewhere, so
  //   mu_x = a W, E[x^2] = a^2 W, var_x = a^2 W (1 - W), cov = a b W (1 - W),
  //   SSIM(p) = (2abW^2 + C1)(2abW(1-W) + C2) / (((a^2+b^2)W^2 + C1)((a^2+b^2)W(1-W) + C2)).
  // W(p) comes from a direct 2-D loop over the window.
  static const Window2d window;
  constexpr int r = Window2d::kRadius;
  const int width = 14, height = 9;
  const double a = 0.25, b = 0.625;
  double sum = 0.0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      double inside = 0.0;
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          if (y + dy >= 0 && y + dy < height && x + dx >= 0 && x + dx < width) {
            inside += window.weight[dy + r][dx + r];
          }
        }
      }
      const double spread = inside * (1.0 - inside);
      sum += (2 * a * b * inside * inside + kC1) * (2 * a * b * spread + kC2) /
             (((a * a + b * b) * inside * inside + kC1) * ((a * a + b * b) * spread + kC2));
    }
  }
  const double expected = sum / (width * height);

  const cv::Mat first(height, width, CV_32FC3, cv::Scalar::all(a));
  const cv::Mat second(height, width, CV_32FC3, cv::Scalar::all(b));
  const double zero_padded = ComputeSsim(first, second, WithBorder(SsimBorder::kZeroPadded));
  EXPECT_NEAR(zero_padded, expected, 1e-12);
  // The padded borders see structure that is not there: a lower value than the valid region's.
  EXPECT_LT(zero_padded, (2 * a * b + kC1) / (a * a + b * b + kC1) - 0.01);
}

TEST(Ssim, RandomImageAgainstANoisyCopyMatchesBruteForceForBothBorders) {
  const cv::Mat reference = RandomImage(37, 29, 3);
  // Half the contrast (64..191), so that the noisy copy neither saturates nor drives SSIM to 0.
  cv::Mat smooth_reference;
  reference.convertTo(smooth_reference, CV_8UC3, 0.5, 64.0);
  const cv::Mat rendered = NoisyCopy(smooth_reference, 25, 4);

  for (const SsimBorder border : {SsimBorder::kValid, SsimBorder::kZeroPadded}) {
    const double expected = BruteForceSsim(rendered, smooth_reference, border);
    EXPECT_NEAR(ComputeSsim(rendered, smooth_reference, WithBorder(border)), expected, 1e-9);
    EXPECT_GT(expected, 0.3);
    EXPECT_LT(expected, 0.99);
  }
  EXPECT_GT(std::abs(ComputeSsim(rendered, smooth_reference, WithBorder(SsimBorder::kValid)) -
                     ComputeSsim(rendered, smooth_reference, WithBorder(SsimBorder::kZeroPadded))),
            1e-4);
}

// A mask leaves window centres out of the mean, not pixels out of the windows: images that
// differ only in a block give SSIM 1 once every centre whose window reaches the block is masked,
// and less than 1 when only the block itself is.
TEST(Ssim, MaskedCentresAreLeftOutOfTheMean) {
  const cv::Mat reference = RandomImage(40, 32, 3);
  cv::Mat rendered = reference.clone();
  rendered(cv::Rect(18, 14, 4, 4)).setTo(cv::Scalar(0, 0, 0));
  for (SsimBorder border : {SsimBorder::kValid, SsimBorder::kZeroPadded}) {
    SsimOptions options;
    options.border = border;
    cv::Mat reach(32, 40, CV_8UC1, cv::Scalar(255));
    reach(cv::Rect(18 - 5, 14 - 5, 4 + 10, 4 + 10)).setTo(0);  // the block widened by the radius
    EXPECT_NEAR(ComputeSsim(rendered, reference, options, reach), 1.0, 1e-12);
    cv::Mat block(32, 40, CV_8UC1, cv::Scalar(255));
    block(cv::Rect(18, 14, 4, 4)).setTo(0);
    const double masked_block = ComputeSsim(rendered, reference, options, block);
    EXPECT_LT(masked_block, 1.0 - 1e-3);
    EXPECT_GT(masked_block, ComputeSsim(rendered, reference, options));
    // An all-valid mask is no mask.
    EXPECT_EQ(ComputeSsim(rendered, reference, options, cv::Mat(32, 40, CV_8UC1, cv::Scalar(1))),
              ComputeSsim(rendered, reference, options));
  }
  EXPECT_THROW(ComputeSsim(rendered, reference, SsimOptions(), cv::Mat(10, 10, CV_8UC1)), Error);
}

TEST(Ssim, RejectsImagesSmallerThanTheWindowOnlyForTheValidBorder) {
  const cv::Mat small(10, 12, CV_8UC3, cv::Scalar::all(9));
  EXPECT_NE(ErrorMessage([&] {
              ComputeSsim(small, small);
            }).find("image is 12x10, expected at least 11x11"),
            std::string::npos);
  EXPECT_NEAR(ComputeSsim(small, small, WithBorder(SsimBorder::kZeroPadded)), 1.0, 1e-14);
  EXPECT_EQ(ErrorMessage([&] { ComputeSsim(cv::Mat(20, 30, CV_8UC3), cv::Mat(20, 31, CV_8UC3)); }),
            "rendered image is 30x20, expected 31x20 like the reference");
}

TEST(Ssim, OptionsCheckNamesTheBadField) {
  SsimOptions options;
  EXPECT_NO_THROW(options.Check());
  options.gaussian_sigma = 0.0;
  EXPECT_NE(ErrorMessage([&] { options.Check(); }).find("gaussian_sigma"), std::string::npos);
  options = SsimOptions();
  options.window_radius = 0;
  EXPECT_NE(ErrorMessage([&] { options.Check(); }).find("window_radius"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Depth L1

TEST(DepthL1, MaskedAndUnmaskedMeansOfAHandBuiltMapWithHoles) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Ground truth (m):       rendered (m):
  //   1.0  2.0  0            1.25  0 (hole)  0.5
  //   NaN  1.5  3.0          1.0   1.5       inf (hole)
  const cv::Mat truth = (cv::Mat_<float>(2, 3) << 1.0f, 2.0f, 0.0f, nan, 1.5f, 3.0f);
  const cv::Mat rendered = (cv::Mat_<float>(2, 3) << 1.25f, 0.0f, 0.5f, 1.0f, 1.5f, inf);
  const DepthL1Result result = ComputeDepthL1(rendered, truth);

  // Valid ground truth: 1.0, 2.0, 1.5, 3.0. Errors 0.25, 2.0 (hole), 0, 3.0 (hole):
  // 5.25 m / 4 = 1.3125 m.
  EXPECT_EQ(result.valid_pixels, 4u);
  EXPECT_EQ(result.rendered_holes, 2u);
  EXPECT_DOUBLE_EQ(result.masked_l1_cm, 131.25);
  // All six pixels, NaN and inf read as 0: 0.25 + 2.0 + 0.5 + 1.0 + 0 + 3.0 = 6.75 m / 6.
  EXPECT_EQ(result.total_pixels, 6u);
  EXPECT_DOUBLE_EQ(result.unmasked_l1_cm, 112.5);
}

TEST(DepthL1, NoValidGroundTruthGivesNaNAndACountOfZero) {
  const cv::Mat zeros = cv::Mat::zeros(3, 3, CV_32FC1);
  const DepthL1Result result = ComputeDepthL1(cv::Mat(3, 3, CV_32FC1, cv::Scalar(2.0)), zeros);
  EXPECT_EQ(result.valid_pixels, 0u);
  EXPECT_TRUE(std::isnan(result.masked_l1_cm));
  EXPECT_DOUBLE_EQ(result.unmasked_l1_cm, 200.0);
}

TEST(DepthL1, RejectsDifferentSizesAndTypes) {
  const cv::Mat truth = cv::Mat::zeros(480, 640, CV_32FC1);
  EXPECT_EQ(ErrorMessage([&] { ComputeDepthL1(cv::Mat::zeros(240, 320, CV_32FC1), truth); }),
            "rendered depth is 320x240, expected 640x480 like the ground truth");
  EXPECT_NE(ErrorMessage([&] {
              ComputeDepthL1(cv::Mat::zeros(480, 640, CV_16UC1), truth);
            }).find("rendered depth is 16-bit single-channel, expected 32-bit float"),
            std::string::npos);
}

TEST(ValidDepthMask, SelectsFinitePositiveDepths) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat depth = (cv::Mat_<float>(1, 5) << 0.0f, 1.0f, nan, -2.0f, 0.001f);
  const cv::Mat mask = ValidDepthMask(depth);
  ASSERT_EQ(mask.type(), CV_8UC1);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 2), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 3), 0);
  EXPECT_EQ(mask.at<std::uint8_t>(0, 4), 255);
}

}  // namespace
}  // namespace rgbds

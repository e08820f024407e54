#include "rgbds/eval/image_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

constexpr int kChannels = 3;

// `what`: "image" or "depth"; `reference_role`: "reference" or "ground truth".
void CheckSameSize(const cv::Mat& rendered, const cv::Mat& reference, const char* what,
                   const char* reference_role) {
  RGBDS_CHECK(!reference.empty(), "{} {} is empty, expected an image", reference_role, what);
  RGBDS_CHECK(!rendered.empty(), "rendered {} is empty, expected {}x{} like the {}", what,
              reference.cols, reference.rows, reference_role);
  RGBDS_CHECK(rendered.size() == reference.size(),
              "rendered {} is {}x{}, expected {}x{} like the {}", what, rendered.cols,
              rendered.rows, reference.cols, reference.rows, reference_role);
}

// Checks that `image` is a supported colour image (CV_8UC3, or CV_32FC3 without NaN/infinity).
void CheckColourImage(const cv::Mat& image, const char* role) {
  if (image.type() == CV_32FC3) {
    RGBDS_CHECK(cv::checkRange(image), "{} image holds NaN or infinite values, expected [0, 1]",
                role);
    return;
  }
  RGBDS_CHECK(image.type() == CV_8UC3,
              "{} image is {}, expected 8-bit 3-channel or 32-bit float 3-channel (RGB)", role,
              DescribeImageType(image));
}

void CheckColourPair(const cv::Mat& rendered, const cv::Mat& reference) {
  CheckSameSize(rendered, reference, "image", "reference");
  CheckColourImage(rendered, "rendered");
  CheckColourImage(reference, "reference");
}

void CheckMask(const cv::Mat& mask, const cv::Mat& reference, const char* metric) {
  RGBDS_CHECK(mask.type() == CV_8UC1, "{} mask is {}, expected 8-bit single-channel", metric,
              DescribeImageType(mask));
  RGBDS_CHECK(mask.size() == reference.size(), "{} mask is {}x{}, expected {}x{} like the images",
              metric, mask.cols, mask.rows, reference.cols, reference.rows);
}

// Row `row` of a checked colour image on the [0, 1] scale, channels interleaved (3 * cols values).
void ReadUnitRow(const cv::Mat& image, int row, double* out) {
  const int count = kChannels * image.cols;
  if (image.depth() == CV_8U) {
    const std::uint8_t* values = image.ptr<std::uint8_t>(row);
    for (int i = 0; i < count; ++i) out[i] = values[i] / 255.0;
  } else {
    const float* values = image.ptr<float>(row);
    for (int i = 0; i < count; ++i) out[i] = values[i];
  }
}

void CheckDepth(const cv::Mat& depth, const char* role) {
  RGBDS_CHECK(depth.type() == CV_32FC1,
              "{} depth is {}, expected 32-bit float single-channel metres", role,
              DescribeImageType(depth));
}

// The 1-D Gaussian of the SSIM window, normalised so that its outer product sums to 1.
std::vector<double> GaussianTaps(const SsimOptions& options) {
  std::vector<double> taps;
  double sum = 0.0;
  for (int i = -options.window_radius; i <= options.window_radius; ++i) {
    taps.push_back(std::exp(-0.5 * i * i / (options.gaussian_sigma * options.gaussian_sigma)));
    sum += taps.back();
  }
  for (double& tap : taps) tap /= sum;
  return taps;
}

// One channel of a checked colour image on the [0, 1] scale, row by row, surrounded by `padding`
// zero pixels on every side.
class PaddedChannel {
 public:
  PaddedChannel(const cv::Mat& image, int channel, int padding)
      : image_(image), channel_(channel), padding_(padding) {}

  int rows() const { return image_.rows + 2 * padding_; }
  int cols() const { return image_.cols + 2 * padding_; }

  // Writes the cols() values of padded row `row`.
  void Read(int row, double* out) const {
    const int image_row = row - padding_;
    if (image_row < 0 || image_row >= image_.rows) {
      std::fill(out, out + cols(), 0.0);
      return;
    }
    std::fill(out, out + padding_, 0.0);
    std::fill(out + padding_ + image_.cols, out + cols(), 0.0);
    double* inside = out + padding_;
    if (image_.depth() == CV_8U) {
      const std::uint8_t* values = image_.ptr<std::uint8_t>(image_row) + channel_;
      for (int col = 0; col < image_.cols; ++col) inside[col] = values[kChannels * col] / 255.0;
    } else {
      const float* values = image_.ptr<float>(image_row) + channel_;
      for (int col = 0; col < image_.cols; ++col) inside[col] = values[kChannels * col];
    }
  }

 private:
  const cv::Mat& image_;
  int channel_;
  int padding_;
};

// The five windowed statistics SSIM needs: E[x], E[y], E[x^2], E[y^2], E[xy].
constexpr int kMoments = 5;

// out[j] = sum_k taps[k] * in[j + k] for j in [0, count): a "valid" 1-D correlation.
void Correlate(const std::vector<double>& taps, const double* __restrict in, int count,
               double* __restrict out) {
  std::fill(out, out + count, 0.0);
  for (std::size_t k = 0; k < taps.size(); ++k) {
    const double tap = taps[k];
    const double* shifted = in + k;
    for (int j = 0; j < count; ++j) out[j] += tap * shifted[j];
  }
}

// Mean over the "valid" positions (windows entirely inside the padded planes) of the SSIM map of
// two channels. The separable Gaussian runs horizontally on each input row as it is read, and
// vertically over a ring of the last taps.size() filtered rows, so memory stays a few rows.
// `mask` (CV_8UC1 of the unpadded image, or empty): only the map positions whose window centre
// is a non-zero mask pixel count; `centre_offset` = radius - padding maps an output position to
// its centre pixel.
double MeanChannelSsim(const PaddedChannel& x, const PaddedChannel& y,
                       const std::vector<double>& taps, double c1, double c2, const cv::Mat& mask,
                       int centre_offset) {
  const int window = static_cast<int>(taps.size());
  const int in_cols = x.cols();
  const int out_cols = in_cols - window + 1;
  const int out_rows = x.rows() - window + 1;

  // [5][in_cols]: x, y, x^2, y^2, xy of the current input row.
  std::vector<double> row_moments(static_cast<std::size_t>(kMoments) * in_cols);
  // [window][5][out_cols]: horizontally filtered moments of the last `window` input rows.
  std::vector<double> ring(static_cast<std::size_t>(window) * kMoments * out_cols);
  // [5][out_cols]: fully filtered moments of the current output row.
  std::vector<double> local(static_cast<std::size_t>(kMoments) * out_cols);

  const auto filter_row_horizontally = [&](int row) {
    double* values_x = row_moments.data();
    double* values_y = values_x + in_cols;
    double* squares_x = values_y + in_cols;
    double* squares_y = squares_x + in_cols;
    double* products = squares_y + in_cols;
    x.Read(row, values_x);
    y.Read(row, values_y);
    for (int j = 0; j < in_cols; ++j) {
      squares_x[j] = values_x[j] * values_x[j];
      squares_y[j] = values_y[j] * values_y[j];
      products[j] = values_x[j] * values_y[j];
    }
    double* slot = ring.data() + static_cast<std::size_t>(row % window) * kMoments * out_cols;
    for (int m = 0; m < kMoments; ++m) {
      Correlate(taps, row_moments.data() + m * in_cols, out_cols, slot + m * out_cols);
    }
  };

  for (int row = 0; row < window - 1; ++row) filter_row_horizontally(row);
  double sum = 0.0;
  std::size_t counted = 0;
  for (int out_row = 0; out_row < out_rows; ++out_row) {
    filter_row_horizontally(out_row + window - 1);
    for (int m = 0; m < kMoments; ++m) {
      double* __restrict filtered = local.data() + m * out_cols;
      std::fill(filtered, filtered + out_cols, 0.0);
      for (int k = 0; k < window; ++k) {
        const double tap = taps[k];
        const double* __restrict source =
            ring.data() +
            (static_cast<std::size_t>((out_row + k) % window) * kMoments + m) * out_cols;
        for (int j = 0; j < out_cols; ++j) filtered[j] += tap * source[j];
      }
    }
    const double* mean_x = local.data();
    const double* mean_y = mean_x + out_cols;
    const double* mean_xx = mean_y + out_cols;
    const double* mean_yy = mean_xx + out_cols;
    const double* mean_xy = mean_yy + out_cols;
    const std::uint8_t* mask_row =
        mask.empty() ? nullptr : mask.ptr<std::uint8_t>(out_row + centre_offset) + centre_offset;
    double row_sum = 0.0;
    for (int j = 0; j < out_cols; ++j) {
      if (mask_row != nullptr && mask_row[j] == 0) continue;
      const double variance_x = mean_xx[j] - mean_x[j] * mean_x[j];
      const double variance_y = mean_yy[j] - mean_y[j] * mean_y[j];
      const double covariance = mean_xy[j] - mean_x[j] * mean_y[j];
      row_sum +=
          ((2.0 * mean_x[j] * mean_y[j] + c1) * (2.0 * covariance + c2)) /
          ((mean_x[j] * mean_x[j] + mean_y[j] * mean_y[j] + c1) * (variance_x + variance_y + c2));
      ++counted;
    }
    sum += row_sum;
  }
  return counted == 0 ? std::numeric_limits<double>::quiet_NaN()
                      : sum / static_cast<double>(counted);
}

}  // namespace

double PsnrFromMse(double mse) {
  if (mse == 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(1.0 / mse);
}

PsnrResult ComputePsnr(const cv::Mat& rendered, const cv::Mat& reference, const cv::Mat& mask) {
  CheckColourPair(rendered, reference);
  if (!mask.empty()) CheckMask(mask, reference, "PSNR");

  std::vector<double> rendered_row(static_cast<std::size_t>(kChannels) * reference.cols);
  std::vector<double> reference_row(rendered_row.size());
  std::array<double, kChannels> squared_error_sum{};
  std::size_t pixel_count = 0;
  for (int row = 0; row < reference.rows; ++row) {
    ReadUnitRow(rendered, row, rendered_row.data());
    ReadUnitRow(reference, row, reference_row.data());
    const std::uint8_t* mask_row = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(row);
    for (int col = 0; col < reference.cols; ++col) {
      if (mask_row != nullptr && mask_row[col] == 0) continue;
      ++pixel_count;
      for (int c = 0; c < kChannels; ++c) {
        const double difference =
            rendered_row[kChannels * col + c] - reference_row[kChannels * col + c];
        squared_error_sum[c] += difference * difference;
      }
    }
  }

  PsnrResult result;
  result.pixel_count = pixel_count;
  if (pixel_count == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    result.mse = nan;
    result.psnr_db = nan;
    result.channel_mse = {nan, nan, nan};
    result.mean_channel_psnr_db = nan;
    return result;
  }
  double channel_psnr_sum = 0.0;
  for (int c = 0; c < kChannels; ++c) {
    result.channel_mse[c] = squared_error_sum[c] / static_cast<double>(pixel_count);
    channel_psnr_sum += PsnrFromMse(result.channel_mse[c]);
  }
  result.mse = (squared_error_sum[0] + squared_error_sum[1] + squared_error_sum[2]) /
               (static_cast<double>(kChannels) * static_cast<double>(pixel_count));
  result.psnr_db = PsnrFromMse(result.mse);
  result.mean_channel_psnr_db = channel_psnr_sum / kChannels;
  return result;
}

void SsimOptions::Check() const {
  RGBDS_CHECK(std::isfinite(gaussian_sigma) && gaussian_sigma > 0.0,
              "SSIM gaussian_sigma is {}, expected a positive number of pixels", gaussian_sigma);
  RGBDS_CHECK(window_radius >= 1 && window_radius <= 50,
              "SSIM window_radius is {}, expected 1..50 pixels", window_radius);
  RGBDS_CHECK(std::isfinite(k1) && k1 > 0.0, "SSIM k1 is {}, expected a positive number", k1);
  RGBDS_CHECK(std::isfinite(k2) && k2 > 0.0, "SSIM k2 is {}, expected a positive number", k2);
  RGBDS_CHECK(std::isfinite(data_range) && data_range > 0.0,
              "SSIM data_range is {}, expected a positive number", data_range);
}

double ComputeSsim(const cv::Mat& rendered, const cv::Mat& reference, const SsimOptions& options,
                   const cv::Mat& mask) {
  options.Check();
  CheckColourPair(rendered, reference);
  if (!mask.empty()) CheckMask(mask, reference, "SSIM");
  const int window = 2 * options.window_radius + 1;
  const bool valid = options.border == SsimBorder::kValid;
  RGBDS_CHECK(!valid || (reference.cols >= window && reference.rows >= window),
              "image is {}x{}, expected at least {}x{} for SSIM over the valid region of its "
              "{}x{} window",
              reference.cols, reference.rows, window, window, window, window);

  const std::vector<double> taps = GaussianTaps(options);
  const double c1 = (options.k1 * options.data_range) * (options.k1 * options.data_range);
  const double c2 = (options.k2 * options.data_range) * (options.k2 * options.data_range);
  // kValid: no padding, the map covers the windows inside the image (skimage's cropped map);
  // kZeroPadded: `radius` zeros around the image, the map covers every pixel.
  const int padding = valid ? 0 : options.window_radius;
  double sum = 0.0;
  for (int c = 0; c < kChannels; ++c) {
    sum +=
        MeanChannelSsim(PaddedChannel(rendered, c, padding), PaddedChannel(reference, c, padding),
                        taps, c1, c2, mask, options.window_radius - padding);
  }
  return sum / kChannels;
}

DepthL1Result ComputeDepthL1(const cv::Mat& rendered_depth, const cv::Mat& ground_truth_depth) {
  CheckSameSize(rendered_depth, ground_truth_depth, "depth", "ground truth");
  CheckDepth(ground_truth_depth, "ground-truth");
  CheckDepth(rendered_depth, "rendered");

  const auto read = [](float metres) { return std::isfinite(metres) ? double{metres} : 0.0; };
  double masked_sum = 0.0;
  double unmasked_sum = 0.0;
  DepthL1Result result;
  for (int row = 0; row < ground_truth_depth.rows; ++row) {
    const float* rendered_row = rendered_depth.ptr<float>(row);
    const float* truth_row = ground_truth_depth.ptr<float>(row);
    for (int col = 0; col < ground_truth_depth.cols; ++col) {
      const double truth = read(truth_row[col]);
      const double rendered = read(rendered_row[col]);
      const double error = std::abs(rendered - truth);
      unmasked_sum += error;
      if (truth > 0.0) {
        masked_sum += error;
        ++result.valid_pixels;
        if (rendered == 0.0) ++result.rendered_holes;
      }
    }
  }
  result.total_pixels = ground_truth_depth.total();
  result.masked_l1_cm = result.valid_pixels == 0 ? std::numeric_limits<double>::quiet_NaN()
                                                 : kCentimetresPerMetre * masked_sum /
                                                       static_cast<double>(result.valid_pixels);
  result.unmasked_l1_cm =
      kCentimetresPerMetre * unmasked_sum / static_cast<double>(result.total_pixels);
  return result;
}

cv::Mat ValidDepthMask(const cv::Mat& depth) {
  RGBDS_CHECK(!depth.empty(), "depth is empty, expected a 32-bit float single-channel image");
  CheckDepth(depth, "the");
  cv::Mat mask(depth.size(), CV_8UC1);
  for (int row = 0; row < depth.rows; ++row) {
    const float* depth_row = depth.ptr<float>(row);
    std::uint8_t* mask_row = mask.ptr<std::uint8_t>(row);
    for (int col = 0; col < depth.cols; ++col) {
      mask_row[col] = std::isfinite(depth_row[col]) && depth_row[col] > 0.0f ? 255 : 0;
    }
  }
  return mask;
}

}  // namespace rgbds

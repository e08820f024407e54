#pragma once

#include <array>
#include <cstddef>

#include <opencv2/core.hpp>

namespace rgbds {

// Per-image colour and depth metrics of a rendered view against the dataset's frame. Every
// function compares one pair of images; the figures papers print are means of these per-frame
// values over the evaluated frames (which frames is the evaluation protocol's business).
//
// Colour images are CV_8UC3 (divided by 255) or CV_32FC3 already in [0, 1] (taken as is, not
// clamped; NaN or infinity is an error), in the same channel order (RGB for this project's
// readers; PSNR and SSIM do not depend on the order, LPIPS does). The two images of a pair may
// have different ones of these two types. Every function throws rgbds::Error for images of
// different sizes ("rendered image is 320x240, expected 640x480 like the reference"), an
// unsupported type or an empty image.

// ---------------------------------------------------------------------------------------------
// PSNR

struct PsnrResult {
  // Mean squared error over the used pixels and all three channels, on the [0, 1] scale.
  double mse = 0.0;
  // 10 * log10(1 / mse) in dB: +infinity for identical images (mse == 0; JSON has no infinity,
  // so the caller writes null), NaN when pixel_count == 0.
  double psnr_db = 0.0;
  // Pixels used: all of them, or those where the mask is non-zero. Each contributes 3 values.
  std::size_t pixel_count = 0;
  // Mean squared error of each channel alone over the same pixels; mse is their mean.
  std::array<double, 3> channel_mse{};
  // Mean over the channels of 10 * log10(1 / channel_mse[c]): what SplaTAM's calc_psnr returns
  // for a 3xHxW tensor (it views the tensor as 3 rows and averages the per-row PSNRs), and what
  // the RGBDS-SLAM reference code reports. Never smaller than psnr_db (Jensen), +infinity when
  // one channel is identical; not the PSNR.
  double mean_channel_psnr_db = 0.0;
};

// PSNR of `rendered` against `reference` over all pixels, or over the pixels where `mask`
// (CV_8UC1, same size; empty = all pixels) is non-zero: the MSE is then the mean over the
// selected pixels only. That is MonoGS's "valid pixels" PSNR when the mask is ValidDepthMask of
// the ground-truth depth. SplaTAM and SGS-SLAM instead zero the invalid pixels in both images and
// average over all pixels, which divides the MSE by the valid fraction f and adds -10 log10(f) dB;
// mse * pixel_count / (width * height) reproduces their MSE.
PsnrResult ComputePsnr(const cv::Mat& rendered, const cv::Mat& reference,
                       const cv::Mat& mask = cv::Mat());

// 10 * log10(1 / mse) for images on the [0, 1] scale; +infinity for mse == 0, NaN for a NaN mse.
double PsnrFromMse(double mse);

// ---------------------------------------------------------------------------------------------
// SSIM

// Where the SSIM map is evaluated and averaged. Both use an 11x11 Gaussian window (sigma 1.5,
// weights normalised to sum 1), C1 = (0.01 L)^2, C2 = (0.03 L)^2 with L = 1 (the data range of
// [0, 1] images), population (not sample) covariances, one SSIM map per channel, and the mean of
// the three channel means.
enum class SsimBorder {
  // scikit-image's structural_similarity(..., gaussian_weights=True, sigma=1.5,
  // use_sample_covariance=False, data_range=1, channel_axis=-1): the SSIM map is averaged over
  // the pixels whose whole window lies inside the image (a border of 5 pixels is cropped), so
  // no padding enters the result. Images must be at least 11x11. (skimage computes in float32
  // when handed float32 arrays; the values here are the float64 ones.)
  kValid,
  // The 3DGS training code (also Photo-SLAM and MonoGS): conv2d with zero padding of 5 and the
  // mean over the full map, so the border windows see zeros (lower means, different variances).
  kZeroPadded,
};

struct SsimOptions {
  // Border convention (see SsimBorder).
  SsimBorder border = SsimBorder::kValid;
  // Standard deviation of the Gaussian window, pixels.
  double gaussian_sigma = 1.5;
  // Half width of the window: 2 * radius + 1 taps per axis (skimage: int(3.5 * sigma + 0.5)).
  int window_radius = 5;
  // C1 = (k1 * data_range)^2.
  double k1 = 0.01;
  // C2 = (k2 * data_range)^2.
  double k2 = 0.03;
  // Dynamic range of the pixel values (1 for images on the [0, 1] scale).
  double data_range = 1.0;

  // Throws rgbds::Error naming the first field out of range.
  void Check() const;
};

// Mean SSIM of `rendered` against `reference`, computed in double precision with a separable
// Gaussian filter. 1 for identical images. For two constant images a and b (on [0, 1]) and
// kValid it is (2ab + C1) / (a^2 + b^2 + C1). Throws rgbds::Error for kValid on an image smaller
// than the window. `mask` (CV_8UC1, the images' size; empty = every pixel): the mean is over the
// map positions whose window centre is a non-zero mask pixel (NaN when none is); the windows
// themselves are unchanged.
double ComputeSsim(const cv::Mat& rendered, const cv::Mat& reference,
                   const SsimOptions& options = SsimOptions(), const cv::Mat& mask = cv::Mat());

// ---------------------------------------------------------------------------------------------
// Depth

struct DepthL1Result {
  // Mean |rendered - gt| in centimetres over the pixels where the ground-truth depth is valid
  // (finite and > 0): SplaTAM's and SGS-SLAM's "Depth L1". A rendered depth that is 0 or
  // non-finite there counts as 0, i.e. as an error of |gt| (a hole in the render is an error,
  // not a pixel left out). NaN when valid_pixels == 0.
  double masked_l1_cm = 0.0;
  // Pixels with a valid ground-truth depth (the denominator of masked_l1_cm).
  std::size_t valid_pixels = 0;
  // Of those, the pixels where the rendered depth is 0 or non-finite (each counted as |gt|).
  std::size_t rendered_holes = 0;
  // Mean |rendered - gt| in centimetres over all pixels, gt = 0 included (non-finite values of
  // either map read as 0): what the RGBDS-SLAM reference code computes. Where gt is missing the
  // rendered depth itself is the "error", so this is not comparable with masked_l1_cm; report it
  // only side by side, labelled "unmasked".
  double unmasked_l1_cm = 0.0;
  // All pixels (the denominator of unmasked_l1_cm).
  std::size_t total_pixels = 0;
};

// Depth L1 of a rendered depth map against the ground truth, both CV_32FC1 in metres of the same
// size (0 = missing, as rgbds::ReadDepthImage gives them). Throws rgbds::Error for other types or
// different sizes.
DepthL1Result ComputeDepthL1(const cv::Mat& rendered_depth, const cv::Mat& ground_truth_depth);

// CV_8UC1 mask, 255 where the CV_32FC1 depth (metres) is finite and > 0, 0 elsewhere: the
// "valid-depth pixels" of the masked PSNR.
cv::Mat ValidDepthMask(const cv::Mat& depth);

}  // namespace rgbds

#pragma once

// The training losses of rgbds/gaussian/losses.h on the device: the same definitions (L1, masked
// depth L1, the 3DGS SSIM and their combination in TrainingLoss) and the same exact gradients with
// respect to the rendered images, in float arithmetic like the CPU, so that the device-resident
// trainer optimises the loss the CPU trainer does. Plain C++ (no CUDA header): host code of any
// module can include it. Kernels and launches are in loss_kernels.cu.
//
// Images are planar float [C, H, W] in device memory. Every reduction is a fixed-order two-stage
// sum in double (per-block partial sums, then one block per sum in a fixed order), so two
// evaluations of the same images give bit-identical losses and gradients.

#include <cstddef>

#include "device_array.h"

namespace rgbds::cuda {

// Mirrors rgbds::TrainingLossOptions (less `threads`); see losses.h for the meaning of each field.
struct DeviceLossOptions {
  float rgb_ssim_lambda = 0.2f;       // weight of (1 - SSIM) in the colour loss, in [0, 1]
  float semantic_ssim_lambda = 0.2f;  // the same split for the semantic loss, in [0, 1]
  bool use_depth = true;              // add the masked depth L1 (when a target depth is given)
  bool use_semantic = true;           // add the semantic loss (when a target semantic is given)
  float depth_weight = 1.0f;          // factor of L_depth in the total, finite and >= 0
  float semantic_weight = 1.0f;       // factor of L_sem in the total, finite and >= 0

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// Mirrors rgbds::TrainingLossTerms field by field (same meanings, same double arithmetic).
struct DeviceLossTerms {
  double rgb_l1 = 0.0;
  double rgb_ssim = 0.0;  // mean SSIM (a similarity: the loss uses 1 - rgb_ssim)
  double rgb = 0.0;       // (1 - lambda_r) rgb_l1 + lambda_r (1 - rgb_ssim)
  double depth = 0.0;     // masked depth L1 (0 when the depth term is off)
  std::size_t depth_valid_count = 0;
  double semantic_l1 = 0.0;
  double semantic_ssim = 0.0;
  double semantic = 0.0;  // (1 - lambda_s) semantic_l1 + lambda_s (1 - semantic_ssim)
  double total = 0.0;     // rgb + depth_weight depth + semantic_weight semantic
};

// rgbds::TrainingLoss on the device. Keeps its scratch buffers across calls (no allocation once
// they are large enough for the image size); one object is used by one host thread at a time.
class DeviceTrainingLoss {
 public:
  explicit DeviceTrainingLoss(const DeviceLossOptions& options = {});

  const DeviceLossOptions& options() const { return options_; }

  // All pointers are device memory. rendered_* are the rasterizer outputs (rgb [3, H, W], depth
  // [1, H, W] as the rasterizer gives it, semantic [3, H, W]); target_depth / target_semantic may
  // be null, which switches their term off (as use_depth / use_semantic = false do). Overwrites
  // (not adds) grad_rgb [3, H, W] with dL/d(rendered_rgb), and grad_depth [H, W] / grad_semantic
  // [3, H, W] when their term is on; a gradient image of a switched-off term is not touched (the
  // caller treats it as zero, see depth_on() / semantic_on()). A null gradient pointer skips that
  // gradient (loss only). rendered_depth / rendered_semantic may be null when their term is off.
  // Asynchronous on the default stream: the terms stay on the device until Terms().
  // Throws rgbds::Error for a non-positive size or a missing image of a term that is on.
  void Evaluate(int width, int height, const float* rendered_rgb, const float* rendered_depth,
                const float* rendered_semantic, const float* target_rgb, const float* target_depth,
                const float* target_semantic, float* grad_rgb, float* grad_depth,
                float* grad_semantic);

  // Which terms (and so which gradient images) the last Evaluate computed.
  bool depth_on() const { return depth_on_; }
  bool semantic_on() const { return semantic_on_; }

  // The terms of the last Evaluate (all zero before the first): copies them to the host, which
  // waits for the evaluation to finish.
  DeviceLossTerms Terms() const;
  // The same terms in device memory (one DeviceLossTerms, written by the last Evaluate; null
  // before the first), for a caller that keeps them on the device.
  const DeviceLossTerms* device_terms() const { return terms_.data(); }

 private:
  DeviceLossOptions options_;
  bool depth_on_ = false;
  bool semantic_on_ = false;
  // [L1 rgb blocks + SSIM rgb blocks + 2 x depth blocks + L1 semantic blocks + SSIM semantic
  // blocks] per-block partial sums of every term (segments laid out in loss_kernels.cu).
  DeviceArray<double> block_sums_;
  DeviceArray<double> term_sums_;       // [6] the sum of each segment
  DeviceArray<float> ssim_partials_;    // [3, 3, H, W] dS/dm_x, dS/de_xx, dS/de_xy of one image
  DeviceArray<DeviceLossTerms> terms_;  // [1]
};

// Building blocks of DeviceTrainingLoss (exposed for the tests). All pointers are device memory;
// each returns its result by copying it to the host (synchronising) and allocates its own
// scratch, so they are meant for tests, not for a training loop.

// Mean |a - b| over n values (the double sum of the float |a_i - b_i|, as rgbds::L1Loss). When
// grad is not null, overwrites grad[i] with (weight / n) sign(a_i - b_i), sign(0) = 0.
double DeviceL1(const float* a, const float* b, std::size_t n, float weight, float* grad);

struct DeviceDepthLossResult {
  double loss = 0.0;            // mean |rendered - target| over the valid pixels (0 when none)
  std::size_t valid_count = 0;  // pixels whose target is finite and > 0
};

// Masked depth L1 of n pixels (rgbds::DepthL1Loss). When grad is not null, overwrites it with
// (weight / valid_count) sign(rendered - target) at valid pixels and 0 elsewhere.
DeviceDepthLossResult DeviceDepthL1(const float* rendered, const float* target, std::size_t n,
                                    float weight, float* grad);

// Mean SSIM of a [channels, height, width] pair (rgbds::SsimEvaluator). When grad is not null
// and weight is not zero, ADDS weight * d(mean SSIM)/d(rendered) into grad [channels, H, W].
double DeviceSsim(int width, int height, int channels, const float* rendered, const float* target,
                  float weight, float* grad);

}  // namespace rgbds::cuda

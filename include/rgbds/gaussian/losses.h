#pragma once

#include <cstddef>
#include <vector>

#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// Photometric, depth and semantic losses of Gaussian training with their exact gradients with
// respect to the rendered image. Images are planar FloatImages of any pyramid level; the rendered
// and target images of one term must have the same shape.
//
// Gradient convention: every function *adds* `gradient_weight * dLoss/d(rendered)` into
// `*gradient`, which must already have the rendered image's shape (Reset() it to zero first).
// Adding lets the terms of one image (L1 and SSIM of the colour loss) share one buffer; a null
// `gradient` or a zero weight skips the backward work.

// Mean of |rendered - target| over every element (all channels). Its subgradient at
// rendered == target is taken as 0, so exact agreement pulls nowhere.
double L1Loss(const FloatImage& rendered, const FloatImage& target, float gradient_weight = 0.0f,
              FloatImage* gradient = nullptr);

struct DepthLossResult {
  double loss = 0.0;            // mean |rendered - target| over the valid pixels (0 when none)
  std::size_t valid_count = 0;  // pixels whose target depth is valid
};

// Masked L1 of a depth image ([1, H, W], metres): pixels whose target is not finite or <= 0 (no
// measurement) are left out and get a zero gradient; the mean is over the valid pixels only, so
// the loss does not shrink as holes grow. Subgradient 0 at equality, as L1Loss.
DepthLossResult DepthL1Loss(const FloatImage& rendered, const FloatImage& target,
                            float gradient_weight = 0.0f, FloatImage* gradient = nullptr);

// SSIM as the 3DGS training code computes it: an 11x11 Gaussian window (sigma 1.5, weights
// summing to 1) applied separably with zero padding of 5, population statistics,
// C1 = 0.01^2, C2 = 0.03^2 (data range 1), one SSIM map per channel and the mean over every
// pixel of every channel (border windows see the zeros, as torch's conv2d(padding=5) does).
//
// Gradient (derived in losses.cc): with the window moments m_x = G*x, m_y = G*y, e_xx = G*x^2,
// e_yy = G*y^2, e_xy = G*(x y) the map is S = A B / (C D) with A = 2 m_x m_y + C1,
// B = 2 (e_xy - m_x m_y) + C2, C = m_x^2 + m_y^2 + C1, D = (e_xx - m_x^2) + (e_yy - m_y^2) + C2,
// and d mean(S) / dx = (1/N) [G^T*(dS/dm_x) + 2 x G^T*(dS/de_xx) + y G^T*(dS/de_xy)], where the
// zero-padded correlation G^T is the adjoint of the zero-padded filter (G is symmetric, so the
// same filter). Float arithmetic, like the training code it reproduces.
//
// Threads: each OpenMP thread streams its own band of rows through small ring buffers (about
// 140 rows of W floats, L2-resident), recomputing the 10 rows of context at the band edges, so
// the team never meets at a barrier: it stays fast when the mapper shares the cores with other
// threads, and the gradient does not depend on the thread count (the mean only through the
// order of the band sums). The per-thread buffers are kept, so repeated calls on images of one
// width do not allocate. One object is used by one thread at a time.
class SsimEvaluator {
 public:
  // `threads` = OpenMP threads of the filtering (0 = OpenMP's default).
  explicit SsimEvaluator(int threads = 0);

  // Returns the mean SSIM of `rendered` against `target` (1 for identical images; the training
  // loss uses 1 - SSIM) and adds gradient_weight * d(mean SSIM)/d(rendered) into *gradient.
  double Evaluate(const FloatImage& rendered, const FloatImage& target,
                  float gradient_weight = 0.0f, FloatImage* gradient = nullptr);

  static constexpr int kWindowRadius = 5;      // 11 taps per axis
  static constexpr double kWindowSigma = 1.5;  // pixels
  static constexpr double kC1 = 0.01 * 0.01;
  static constexpr double kC2 = 0.03 * 0.03;

 private:
  int threads_;
  std::vector<float> taps_;  // [2 * kWindowRadius + 1] 1-D normalised Gaussian
  // Per-thread working memory (zero-padded rows and ring buffers of filtered rows, see
  // losses.cc) and each thread's band sum of the SSIM map.
  std::vector<std::vector<float>> thread_scratch_;
  std::vector<double> band_sums_;
};

struct TrainingLossOptions {
  // lambda_r: weight of (1 - SSIM) in the colour loss, (1 - lambda_r) weighs its L1.
  float rgb_ssim_lambda = 0.2f;
  // lambda_s: the same split for the semantic colour loss.
  float semantic_ssim_lambda = 0.2f;
  // Add the masked depth L1 (needs a target depth image).
  bool use_depth = true;
  // Add the semantic colour loss (needs a target semantic image and the rendered semantic image).
  bool use_semantic = true;
  // Factor of L_depth in the total; 1 is the architecture's L = L_rgb + L_depth + L_sem.
  float depth_weight = 1.0f;
  // Factor of L_sem in the total; 1 as above.
  float semantic_weight = 1.0f;
  // OpenMP threads of the SSIM filtering (0 = OpenMP's default).
  int threads = 0;

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// Every term of one evaluation (unweighted by depth_weight / semantic_weight except `total`).
struct TrainingLossTerms {
  double rgb_l1 = 0.0;
  double rgb_ssim = 0.0;  // mean SSIM (a similarity: the loss uses 1 - rgb_ssim)
  double rgb = 0.0;       // (1 - lambda_r) rgb_l1 + lambda_r (1 - rgb_ssim)
  double depth = 0.0;     // masked depth L1 (0 when use_depth is off)
  std::size_t depth_valid_count = 0;
  double semantic_l1 = 0.0;
  double semantic_ssim = 0.0;
  double semantic = 0.0;  // (1 - lambda_s) semantic_l1 + lambda_s (1 - semantic_ssim)
  double total = 0.0;     // rgb + depth_weight depth + semantic_weight semantic
};

// The tightly coupled training loss L = L_rgb + L_depth + L_sem of ARCHITECTURE.md on one view.
// Reuses its SSIM working memory and the caller's gradient images across calls.
class TrainingLoss {
 public:
  explicit TrainingLoss(const TrainingLossOptions& options = {});

  const TrainingLossOptions& options() const { return options_; }

  // Compares `rendered` (the rasterizer's rgb [3,H,W], depth [1,H,W] and, when use_semantic,
  // semantic [3,H,W]) against the targets of the same pyramid level, and when `gradients` is not
  // null fills its rgb, depth and semantic images with dL/d(rendered) (alpha, and the depth /
  // semantic images of a switched-off term, are left empty: a zero gradient). The rendered
  // depth is used as the rasterizer gives it (sum T a z, not divided by alpha). Throws
  // rgbds::Error for missing or mismatched images.
  //
  // `mask` ([1,H,W], 1 = valid, 0 = not; empty = every pixel valid, e.g. ImagePyramidLevel::mask)
  // takes the pixels outside out of every term: the rendered colour and semantic images take the
  // target's values there (so the L1 terms see no difference and the SSIM windows no foreign
  // values), the depth target is taken as missing there, the L1 and 1 - SSIM means are rescaled
  // to the valid pixels' count, and the gradients are zero there. Changing the rendered image
  // outside the mask changes no term and no gradient.
  TrainingLossTerms Evaluate(const RenderOutput& rendered, const FloatImage& target_rgb,
                             const FloatImage& target_depth, const FloatImage& target_semantic,
                             RenderOutputGradients* gradients, const FloatImage& mask = {});

 private:
  TrainingLossOptions options_;
  SsimEvaluator ssim_;
  // Masked evaluations: the rendered images with the targets pasted outside the mask, and the
  // masked depth target (reused buffers).
  FloatImage masked_rgb_, masked_semantic_, masked_depth_;
};

}  // namespace rgbds

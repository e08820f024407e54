#include "rgbds/gaussian/losses.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

constexpr int kRadius = SsimEvaluator::kWindowRadius;
constexpr int kTaps = 2 * kRadius + 1;

void CheckSameShape(const FloatImage& rendered, const FloatImage& target, const char* what) {
  RGBDS_CHECK(!rendered.empty(), "{}: the rendered image is empty", what);
  RGBDS_CHECK(rendered.width == target.width && rendered.height == target.height &&
                  rendered.channels == target.channels,
              "{}: target image is {}x{}x{} (channels x height x width), expected {}x{}x{} like "
              "the rendered image",
              what, target.channels, target.height, target.width, rendered.channels,
              rendered.height, rendered.width);
}

void CheckGradientShape(const FloatImage& rendered, const FloatImage* gradient, const char* what) {
  if (gradient == nullptr) return;
  RGBDS_CHECK(gradient->width == rendered.width && gradient->height == rendered.height &&
                  gradient->channels == rendered.channels &&
                  gradient->data.size() == rendered.data.size(),
              "{}: gradient image is {}x{}x{}, expected {}x{}x{} like the rendered image (Reset() "
              "it before adding a gradient)",
              what, gradient->channels, gradient->height, gradient->width, rendered.channels,
              rendered.height, rendered.width);
}

// Sign with sign(0) = 0: the subgradient of |d| chosen at d = 0.
inline float Sign(float value) { return static_cast<float>((value > 0.0f) - (value < 0.0f)); }

// One output row of the zero-padded horizontal filter: out[i] = sum_k taps[k] padded[i + k],
// where padded holds the row shifted by kRadius with kRadius zeros on each side.
inline void FilterPaddedRow(const float* __restrict padded, const float* __restrict taps, int width,
                            float* __restrict out) {
  for (int i = 0; i < width; ++i) out[i] = taps[0] * padded[i];
  for (int k = 1; k < kTaps; ++k) {
    const float tap = taps[k];
    const float* __restrict source = padded + k;
    for (int i = 0; i < width; ++i) out[i] += tap * source[i];
  }
}

// Rows of the per-thread ring buffers: at least the 11 rows one vertical tap set reads, and a
// power of two so that `row & (kRingRows - 1)` places a row.
constexpr int kRingRows = 16;
static_assert(kRingRows >= kTaps && (kRingRows & (kRingRows - 1)) == 0);

inline float* RingRow(float* ring, int width, int row) {
  return ring + static_cast<std::size_t>(row & (kRingRows - 1)) * width;
}

// One output row y of the zero-padded vertical filter, reading the input rows from a ring that
// holds rows y - kRadius .. y + kRadius (those inside the image); rows outside contribute zero.
inline void FilterRingColumn(const float* ring, const float* __restrict taps, int width, int height,
                             int y, float* __restrict out) {
  const int k_begin = std::max(0, kRadius - y);
  const int k_end = std::min(kTaps, height - y + kRadius);
  std::fill(out, out + width, 0.0f);
  for (int k = k_begin; k < k_end; ++k) {
    const float tap = taps[k];
    const float* __restrict source =
        ring + static_cast<std::size_t>((y + k - kRadius) & (kRingRows - 1)) * width;
    for (int i = 0; i < width; ++i) out[i] += tap * source[i];
  }
}

}  // namespace

double L1Loss(const FloatImage& rendered, const FloatImage& target, float gradient_weight,
              FloatImage* gradient) {
  CheckSameShape(rendered, target, "L1 loss");
  CheckGradientShape(rendered, gradient, "L1 loss");
  const std::size_t count = rendered.data.size();
  const float* __restrict r = rendered.data.data();
  const float* __restrict t = target.data.data();
  double sum = 0.0;
#pragma omp simd reduction(+ : sum)
  for (std::size_t i = 0; i < count; ++i) sum += std::abs(r[i] - t[i]);
  if (gradient != nullptr && gradient_weight != 0.0f) {
    const float scale = gradient_weight / static_cast<float>(count);
    float* __restrict g = gradient->data.data();
#pragma omp simd
    for (std::size_t i = 0; i < count; ++i) g[i] += scale * Sign(r[i] - t[i]);
  }
  return sum / static_cast<double>(count);
}

DepthLossResult DepthL1Loss(const FloatImage& rendered, const FloatImage& target,
                            float gradient_weight, FloatImage* gradient) {
  CheckSameShape(rendered, target, "depth L1 loss");
  RGBDS_CHECK(rendered.channels == 1, "depth L1 loss: depth image has {} channels, expected 1",
              rendered.channels);
  CheckGradientShape(rendered, gradient, "depth L1 loss");
  const std::size_t count = rendered.data.size();
  const float* r = rendered.data.data();
  const float* t = target.data.data();
  double sum = 0.0;
  std::size_t valid = 0;
  for (std::size_t i = 0; i < count; ++i) {
    if (!(std::isfinite(t[i]) && t[i] > 0.0f)) continue;
    sum += std::abs(r[i] - t[i]);
    ++valid;
  }
  DepthLossResult result;
  result.valid_count = valid;
  if (valid == 0) return result;
  result.loss = sum / static_cast<double>(valid);
  if (gradient != nullptr && gradient_weight != 0.0f) {
    const float scale = gradient_weight / static_cast<float>(valid);
    float* g = gradient->data.data();
    for (std::size_t i = 0; i < count; ++i) {
      if (std::isfinite(t[i]) && t[i] > 0.0f) g[i] += scale * Sign(r[i] - t[i]);
    }
  }
  return result;
}

SsimEvaluator::SsimEvaluator(int threads) : threads_(threads), taps_(kTaps) {
  RGBDS_CHECK(threads >= 0, "SSIM threads is {}, expected 0 (OpenMP's default) or more", threads);
  double total = 0.0;
  std::vector<double> weights(kTaps);
  for (int k = 0; k < kTaps; ++k) {
    const double offset = k - kRadius;
    weights[k] = std::exp(-offset * offset / (2.0 * kWindowSigma * kWindowSigma));
    total += weights[k];
  }
  for (int k = 0; k < kTaps; ++k) taps_[k] = static_cast<float>(weights[k] / total);
}

// Derivation of the gradient. Per channel, with x the rendered and y the target plane, the five
// window moments at pixel p are m_x = F(x), m_y = F(y), e_xx = F(x^2), e_yy = F(y^2),
// e_xy = F(x y), where F(f)(p) = sum_{q in image} G(q - p) f(q) is the zero-padded filter.
// S(p) = A B / (C D) depends on x only through m_x, e_xx and e_xy:
//   dA/dm_x = 2 m_y, dB/dm_x = -2 m_y, dC/dm_x = 2 m_x, dD/dm_x = -2 m_x, dD/de_xx = 1,
//   dB/de_xy = 2, so
//   dS/dm_x  = [2 m_y (B - A) - 2 m_x S (D - C)] / (C D),
//   dS/de_xx = -S / D,
//   dS/de_xy = 2 A / (C D).
// With dm_x(p)/dx(q) = G(q - p), de_xx(p)/dx(q) = 2 x(q) G(q - p), de_xy(p)/dx(q) = y(q) G(q - p)
// the chain rule over all p gives
//   d sum_p S(p) / dx(q) = F^T(dS/dm_x)(q) + 2 x(q) F^T(dS/de_xx)(q) + y(q) F^T(dS/de_xy)(q),
// where F^T(g)(q) = sum_{p in image} G(q - p) g(p) is again the zero-padded filter (G is
// symmetric), so the backward pass is three more separable filterings.
double SsimEvaluator::Evaluate(const FloatImage& rendered, const FloatImage& target,
                               float gradient_weight, FloatImage* gradient) {
  CheckSameShape(rendered, target, "SSIM");
  CheckGradientShape(rendered, gradient, "SSIM");
  const bool backward = gradient != nullptr && gradient_weight != 0.0f;
  const int width = rendered.width;
  const int height = rendered.height;
  const int channels = rendered.channels;
  const std::size_t plane = rendered.plane_size();
  const int padded_width = width + 2 * kRadius;
  const int team = std::clamp(threads_ > 0 ? threads_ : omp_get_max_threads(), 1, height);

  // Per-thread layout: five zero-padded input rows, a ring of the five horizontally filtered
  // moment rows, a ring of the three horizontally filtered partial-derivative rows, and five
  // vertically filtered rows: about 140 rows of W floats, so each band streams through L2.
  const std::size_t padded_offset = 0;
  const std::size_t moment_ring_offset = padded_offset + 5 * static_cast<std::size_t>(padded_width);
  const std::size_t partial_ring_offset =
      moment_ring_offset + 5 * static_cast<std::size_t>(kRingRows) * width;
  const std::size_t rows_offset =
      partial_ring_offset + 3 * static_cast<std::size_t>(kRingRows) * width;
  const std::size_t scratch_size = rows_offset + 5 * static_cast<std::size_t>(width);
  if (thread_scratch_.size() < static_cast<std::size_t>(team)) thread_scratch_.resize(team);
  for (auto& scratch : thread_scratch_) {
    // Zeroed whenever the layout changes: the padding columns are never written afterwards.
    if (scratch.size() != scratch_size) scratch.assign(scratch_size, 0.0f);
  }

  const float c1 = static_cast<float>(kC1);
  const float c2 = static_cast<float>(kC2);
  const float* taps = taps_.data();
  const float gradient_scale =
      backward ? gradient_weight / static_cast<float>(plane * channels) : 0.0f;

  // The image is cut into one band of output rows per thread; a band recomputes the 2 kRadius
  // rows of context above and below it that it needs (~5 % extra work for two bands), so bands
  // are independent and threads never wait for each other mid-image. More, dynamically handed
  // out bands were measured no faster when other processes load the cores (what costs there is
  // waking the team). Each band's sum is its own, so the total does not depend on which thread
  // ran which band, and a team smaller than asked for still covers every band.
  const int band_count = team;
  band_sums_.assign(band_count, 0.0);
#pragma omp parallel num_threads(team)
  {
    float* scratch = thread_scratch_[omp_get_thread_num()].data();
    float* padded[5];
    float* moment_ring[5];
    float* rows[5];
    float* partial_ring[3];
    for (int m = 0; m < 5; ++m) {
      padded[m] = scratch + padded_offset + m * static_cast<std::size_t>(padded_width);
      moment_ring[m] =
          scratch + moment_ring_offset + m * static_cast<std::size_t>(kRingRows) * width;
      rows[m] = scratch + rows_offset + m * static_cast<std::size_t>(width);
    }
    for (int m = 0; m < 3; ++m) {
      partial_ring[m] =
          scratch + partial_ring_offset + m * static_cast<std::size_t>(kRingRows) * width;
    }
#pragma omp for schedule(static)
    for (int band = 0; band < band_count; ++band) {
      const int y_begin = height * band / band_count;
      const int y_end = height * (band + 1) / band_count;
      double band_sum = 0.0;
      for (int c = 0; c < channels; ++c) {
        const float* x_plane = rendered.plane(c);
        const float* y_plane = target.plane(c);

        // Horizontal pass of the five moment inputs (x, y, x^2, y^2, x y), row by row on demand.
        // The partial derivatives are needed kRadius rows beyond the band, and their moments
        // another kRadius beyond.
        int next_moment_row = std::max(0, y_begin - (backward ? 2 : 1) * kRadius);
        const auto filter_moments_up_to = [&](int last_row) {
          last_row = std::min(last_row, height - 1);
          for (; next_moment_row <= last_row; ++next_moment_row) {
            const std::size_t offset = static_cast<std::size_t>(next_moment_row) * width;
            const float* x_row = x_plane + offset;
            const float* y_row = y_plane + offset;
            for (int i = 0; i < width; ++i) {
              const float xv = x_row[i];
              const float yv = y_row[i];
              padded[0][kRadius + i] = xv;
              padded[1][kRadius + i] = yv;
              padded[2][kRadius + i] = xv * xv;
              padded[3][kRadius + i] = yv * yv;
              padded[4][kRadius + i] = xv * yv;
            }
            for (int m = 0; m < 5; ++m) {
              FilterPaddedRow(padded[m], taps, width,
                              RingRow(moment_ring[m], width, next_moment_row));
            }
          }
        };

        if (!backward) {
          for (int y = y_begin; y < y_end; ++y) {
            filter_moments_up_to(y + kRadius);
            for (int m = 0; m < 5; ++m)
              FilterRingColumn(moment_ring[m], taps, width, height, y, rows[m]);
            const float* __restrict mx = rows[0];
            const float* __restrict my = rows[1];
            const float* __restrict exx = rows[2];
            const float* __restrict eyy = rows[3];
            const float* __restrict exy = rows[4];
            float row_sum = 0.0f;
#pragma omp simd reduction(+ : row_sum)
            for (int i = 0; i < width; ++i) {
              const float mxy = mx[i] * my[i];
              const float a = 2.0f * mxy + c1;
              const float b = 2.0f * (exy[i] - mxy) + c2;
              const float cc = mx[i] * mx[i] + my[i] * my[i] + c1;
              const float d = (exx[i] - mx[i] * mx[i]) + (eyy[i] - my[i] * my[i]) + c2;
              row_sum += (a * b) / (cc * d);
            }
            band_sum += row_sum;
          }
          continue;
        }

        // Backward: row p of the SSIM map and of its partial derivatives, the partials filtered
        // horizontally into the ring at once; an output row is finished (the vertical adjoint
        // filter) as soon as the partial rows of its window are in.
        const int p_begin = std::max(0, y_begin - kRadius);
        const int p_end = std::min(height, y_end + kRadius);
        int next_output_row = y_begin;
        for (int p = p_begin; p < p_end; ++p) {
          filter_moments_up_to(p + kRadius);
          for (int m = 0; m < 5; ++m)
            FilterRingColumn(moment_ring[m], taps, width, height, p, rows[m]);
          const float* __restrict mx = rows[0];
          const float* __restrict my = rows[1];
          const float* __restrict exx = rows[2];
          const float* __restrict eyy = rows[3];
          const float* __restrict exy = rows[4];
          float* __restrict d_mx = padded[0] + kRadius;
          float* __restrict d_exx = padded[1] + kRadius;
          float* __restrict d_exy = padded[2] + kRadius;
          float row_sum = 0.0f;
#pragma omp simd reduction(+ : row_sum)
          for (int i = 0; i < width; ++i) {
            const float mxy = mx[i] * my[i];
            const float a = 2.0f * mxy + c1;
            const float b = 2.0f * (exy[i] - mxy) + c2;
            const float cc = mx[i] * mx[i] + my[i] * my[i] + c1;
            const float d = (exx[i] - mx[i] * mx[i]) + (eyy[i] - my[i] * my[i]) + c2;
            const float inv_cd = 1.0f / (cc * d);
            const float s = a * b * inv_cd;
            row_sum += s;
            d_mx[i] = (2.0f * my[i] * (b - a) - 2.0f * mx[i] * s * (d - cc)) * inv_cd;
            d_exx[i] = -s / d;
            d_exy[i] = 2.0f * a * inv_cd;
          }
          if (p >= y_begin && p < y_end) band_sum += row_sum;
          for (int m = 0; m < 3; ++m) {
            FilterPaddedRow(padded[m], taps, width, RingRow(partial_ring[m], width, p));
          }

          for (; next_output_row < y_end && std::min(height - 1, next_output_row + kRadius) <= p;
               ++next_output_row) {
            const int y = next_output_row;
            for (int m = 0; m < 3; ++m) {
              FilterRingColumn(partial_ring[m], taps, width, height, y, rows[m]);
            }
            const std::size_t offset = static_cast<std::size_t>(y) * width;
            const float* __restrict f_mx = rows[0];
            const float* __restrict f_exx = rows[1];
            const float* __restrict f_exy = rows[2];
            const float* __restrict x_row = x_plane + offset;
            const float* __restrict y_row = y_plane + offset;
            float* __restrict g_row = gradient->plane(c) + offset;
#pragma omp simd
            for (int i = 0; i < width; ++i) {
              g_row[i] +=
                  gradient_scale * (f_mx[i] + 2.0f * x_row[i] * f_exx[i] + y_row[i] * f_exy[i]);
            }
          }
        }
      }
      band_sums_[band] = band_sum;
    }
  }

  double ssim_sum = 0.0;
  for (double band_sum : band_sums_) ssim_sum += band_sum;
  return ssim_sum / static_cast<double>(plane * channels);
}

void TrainingLossOptions::Check() const {
  RGBDS_CHECK(rgb_ssim_lambda >= 0.0f && rgb_ssim_lambda <= 1.0f,
              "TrainingLossOptions.rgb_ssim_lambda is {}, expected a value in [0, 1]",
              rgb_ssim_lambda);
  RGBDS_CHECK(semantic_ssim_lambda >= 0.0f && semantic_ssim_lambda <= 1.0f,
              "TrainingLossOptions.semantic_ssim_lambda is {}, expected a value in [0, 1]",
              semantic_ssim_lambda);
  RGBDS_CHECK(std::isfinite(depth_weight) && depth_weight >= 0.0f,
              "TrainingLossOptions.depth_weight is {}, expected a finite value >= 0", depth_weight);
  RGBDS_CHECK(std::isfinite(semantic_weight) && semantic_weight >= 0.0f,
              "TrainingLossOptions.semantic_weight is {}, expected a finite value >= 0",
              semantic_weight);
  RGBDS_CHECK(threads >= 0,
              "TrainingLossOptions.threads is {}, expected 0 (OpenMP's default) or more", threads);
}

namespace {

TrainingLossOptions Checked(const TrainingLossOptions& options) {
  options.Check();
  return options;
}

// `rendered` with `target`'s values where mask is 0, into *out.
void PasteOutsideMask(const FloatImage& rendered, const FloatImage& target, const FloatImage& mask,
                      FloatImage* out) {
  CheckSameShape(rendered, target, "masked loss");
  out->Reset(rendered.width, rendered.height, rendered.channels);
  const std::size_t plane = rendered.plane_size();
  const float* valid = mask.plane(0);
  for (int c = 0; c < rendered.channels; ++c) {
    const float* r = rendered.plane(c);
    const float* t = target.plane(c);
    float* o = out->plane(c);
    for (std::size_t p = 0; p < plane; ++p) o[p] = valid[p] != 0.0f ? r[p] : t[p];
  }
}

void ZeroOutsideMask(const FloatImage& mask, FloatImage* gradient) {
  if (gradient == nullptr || gradient->empty()) return;
  const std::size_t plane = gradient->plane_size();
  const float* valid = mask.plane(0);
  for (int c = 0; c < gradient->channels; ++c) {
    float* g = gradient->plane(c);
    for (std::size_t p = 0; p < plane; ++p) g[p] = valid[p] != 0.0f ? g[p] : 0.0f;
  }
}

}  // namespace

TrainingLoss::TrainingLoss(const TrainingLossOptions& options)
    : options_(Checked(options)), ssim_(options.threads) {}

TrainingLossTerms TrainingLoss::Evaluate(const RenderOutput& rendered, const FloatImage& target_rgb,
                                         const FloatImage& target_depth,
                                         const FloatImage& target_semantic,
                                         RenderOutputGradients* gradients, const FloatImage& mask) {
  RGBDS_CHECK(rendered.rgb.channels == 3,
              "training loss: rendered colour has {} channels, expected 3", rendered.rgb.channels);
  // With a mask, the terms are means over all pixels of images that agree outside it, rescaled
  // by all / valid: exactly the valid pixels' mean for the L1 terms, and for 1 - SSIM the mean
  // over the windows the valid pixels' differences reach.
  const bool masked = !mask.empty();
  double scale = 1.0;
  const FloatImage* rgb = &rendered.rgb;
  const FloatImage* semantic = &rendered.semantic;
  const FloatImage* depth_target = &target_depth;
  if (masked) {
    RGBDS_CHECK(mask.channels == 1 && mask.width == rendered.rgb.width &&
                    mask.height == rendered.rgb.height,
                "training loss: the mask is {}x{}x{}, expected 1x{}x{}", mask.channels, mask.width,
                mask.height, rendered.rgb.width, rendered.rgb.height);
    std::size_t valid = 0;
    for (float value : mask.data) valid += value != 0.0f ? 1 : 0;
    RGBDS_CHECK(valid > 0, "training loss: the mask leaves no valid pixel");
    scale = static_cast<double>(mask.data.size()) / static_cast<double>(valid);
    PasteOutsideMask(rendered.rgb, target_rgb, mask, &masked_rgb_);
    rgb = &masked_rgb_;
    if (options_.use_semantic) {
      PasteOutsideMask(rendered.semantic, target_semantic, mask, &masked_semantic_);
      semantic = &masked_semantic_;
    }
    if (options_.use_depth) {
      masked_depth_ = target_depth;
      ZeroOutsideMask(mask, &masked_depth_);  // 0 = no measurement: left out of the depth L1
      depth_target = &masked_depth_;
    }
  }
  const float weight_scale = static_cast<float>(scale);
  TrainingLossTerms terms;
  FloatImage* rgb_gradient = nullptr;
  FloatImage* depth_gradient = nullptr;
  FloatImage* semantic_gradient = nullptr;
  if (gradients != nullptr) {
    // Reset keeps each buffer's allocation, so a steady training loop does not allocate.
    gradients->rgb.Reset(rendered.rgb.width, rendered.rgb.height, 3);
    gradients->alpha.Reset(0, 0, 0);
    gradients->depth.Reset(0, 0, 0);
    gradients->semantic.Reset(0, 0, 0);
    rgb_gradient = &gradients->rgb;
  }

  const float lambda_r = options_.rgb_ssim_lambda;
  terms.rgb_l1 = L1Loss(*rgb, target_rgb, weight_scale * (1.0f - lambda_r), rgb_gradient);
  terms.rgb_ssim = ssim_.Evaluate(*rgb, target_rgb, -weight_scale * lambda_r, rgb_gradient);
  if (masked) {
    terms.rgb_l1 *= scale;
    terms.rgb_ssim = 1.0 - scale * (1.0 - terms.rgb_ssim);
    ZeroOutsideMask(mask, rgb_gradient);
  }
  terms.rgb = (1.0 - lambda_r) * terms.rgb_l1 + lambda_r * (1.0 - terms.rgb_ssim);
  terms.total = terms.rgb;

  if (options_.use_depth) {
    if (gradients != nullptr) {
      gradients->depth.Reset(rendered.depth.width, rendered.depth.height, rendered.depth.channels);
      depth_gradient = &gradients->depth;
    }
    const DepthLossResult depth =
        DepthL1Loss(rendered.depth, *depth_target, options_.depth_weight, depth_gradient);
    terms.depth = depth.loss;
    terms.depth_valid_count = depth.valid_count;
    terms.total += options_.depth_weight * terms.depth;
  }

  if (options_.use_semantic) {
    RGBDS_CHECK(rendered.semantic.channels == 3,
                "training loss: rendered semantic image has {} channels, expected 3",
                rendered.semantic.channels);
    if (gradients != nullptr) {
      gradients->semantic.Reset(rendered.semantic.width, rendered.semantic.height, 3);
      semantic_gradient = &gradients->semantic;
    }
    const float lambda_s = options_.semantic_ssim_lambda;
    const float weight = options_.semantic_weight;
    terms.semantic_l1 = L1Loss(*semantic, target_semantic,
                               weight_scale * weight * (1.0f - lambda_s), semantic_gradient);
    terms.semantic_ssim = ssim_.Evaluate(*semantic, target_semantic,
                                         -weight_scale * weight * lambda_s, semantic_gradient);
    if (masked) {
      terms.semantic_l1 *= scale;
      terms.semantic_ssim = 1.0 - scale * (1.0 - terms.semantic_ssim);
      ZeroOutsideMask(mask, semantic_gradient);
    }
    terms.semantic = (1.0 - lambda_s) * terms.semantic_l1 + lambda_s * (1.0 - terms.semantic_ssim);
    terms.total += weight * terms.semantic;
  }
  return terms;
}

}  // namespace rgbds

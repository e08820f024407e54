// Backward pass of one screen tile (CPU back-end): the forward rule of
// rasterizer_forward_tiles.cc traversed back to front.
//
// Per pixel, with f_i = (c_i, z_i, s_i) and g = dL/d(rgb, depth, semantic), the suffix
//   R_i = sum_{j > i} T_j alpha_j (g . f_j) + T_final (g_rgb . background - g_alpha)
// gives dL/dalpha_i = T_i (g . f_i) - R_i / (1 - alpha_i) for every output at once (alpha and
// background enter only through T_final = prod (1 - alpha_j)). T_i is recovered from the stored
// final transmittance as T_{i+1} / (1 - alpha_i), and only Gaussians at list positions below the
// stored last contributor are visited, so the Gaussian that triggered the transmittance stop (and
// everything behind it) gets no gradient, as it composited nothing. Where alpha was clamped at
// 0.99 the gradient through alpha is zero (the clamp is flat); colour and depth still get theirs.
#include <algorithm>

#include "rasterizer_tiles.h"

namespace rgbds::raster {
namespace {

enum LaneSum : int {
  kSumPower = 0,  // sum dL/dpower
  kSumPowerDu,    // sum dL/dpower du
  kSumPowerDv,
  kSumPowerDuDu,
  kSumPowerDvDv,
  kSumDepth,  // sum T alpha dL/ddepth
  kSumColour,
  kSumSemantic = kSumColour + 3,
  kSumWeight = kSumSemantic + 3,  // sum T alpha (the Gaussian's contribution)
  kLaneSums,
};

}  // namespace

void BackwardTile(const FrameView& frame, int tile, int band, const float* final_transmittance,
                  const std::uint32_t* last_end_image, const OutputGradientPlanes& gradients,
                  const std::int32_t* slot_base, float* slots, TileWorkspace* workspace,
                  TileCounters* counters) {
  const TileGrid& grid = frame.grid;
  const int ts = grid.tile_size;
  const TileBounds bounds = grid.Bounds(tile);
  const int tile_x0 = bounds.x0, tile_y0 = bounds.y0;
  const int valid_w = bounds.width, valid_h = bounds.height;
  const int blocks = ts / kLanes;

  float* __restrict transmittance = workspace->field[0].data();  // [ts, ts]
  float* __restrict suffix = workspace->field[1].data();
  float* __restrict grad_r = workspace->field[2].data();
  float* __restrict grad_g = workspace->field[3].data();
  float* __restrict grad_b = workspace->field[4].data();
  float* __restrict grad_depth = workspace->field[5].data();
  float* __restrict grad_s0 = workspace->field[6].data();
  float* __restrict grad_s1 = workspace->field[7].data();
  float* __restrict grad_s2 = workspace->field[8].data();
  std::int32_t* __restrict last_end = workspace->last_end.data();

  const float* bg = frame.background;
  std::int32_t max_end = 0;
  for (int y = 0; y < ts; ++y) {
    for (int x = 0; x < ts; ++x) {
      const int i = y * ts + x;
      if (x >= valid_w || y >= valid_h) {
        transmittance[i] = 1.0f;
        suffix[i] = grad_r[i] = grad_g[i] = grad_b[i] = grad_depth[i] = 0.0f;
        grad_s0[i] = grad_s1[i] = grad_s2[i] = 0.0f;
        last_end[i] = 0;
        continue;
      }
      const std::size_t p = static_cast<std::size_t>(tile_y0 + y) * grid.width + tile_x0 + x;
      auto read = [p](const float* plane) { return plane != nullptr ? plane[p] : 0.0f; };
      const float t = final_transmittance[p];
      transmittance[i] = t;
      grad_r[i] = read(gradients.rgb[0]);
      grad_g[i] = read(gradients.rgb[1]);
      grad_b[i] = read(gradients.rgb[2]);
      grad_depth[i] = read(gradients.depth);
      grad_s0[i] = read(gradients.semantic[0]);
      grad_s1[i] = read(gradients.semantic[1]);
      grad_s2[i] = read(gradients.semantic[2]);
      suffix[i] =
          t * (grad_r[i] * bg[0] + grad_g[i] * bg[1] + grad_b[i] * bg[2] - read(gradients.alpha));
      last_end[i] = static_cast<std::int32_t>(last_end_image[p]);
      max_end = std::max(max_end, last_end[i]);
    }
  }

  // Largest last contributor per tile row: a Gaussian at a later list position cannot touch it.
  std::int32_t row_end_max[kMaxTileSize];
  for (int y = 0; y < ts; ++y) {
    std::int32_t row_max = 0;
    for (int x = 0; x < ts; ++x) row_max = std::max(row_max, last_end[y * ts + x]);
    row_end_max[y] = row_max;
  }

  const std::uint32_t* list = frame.tile_entries + frame.tile_begin[tile];
  std::uint64_t evaluations = 0;
  std::uint64_t contributions = 0;
  alignas(64) float sums[kLaneSums][kLanes];

  for (int k = max_end - 1; k >= 0; --k) {
    // Records kListPrefetch entries ahead, their slot offsets twice as far, and the slots of the
    // entry whose offset was prefetched last time.
    if (k >= 2 * kListPrefetch) __builtin_prefetch(slot_base + list[k - 2 * kListPrefetch]);
    if (k >= kListPrefetch) {
      const std::uint32_t ahead = list[k - kListPrefetch];
      PrefetchRecord(frame.gaussians + ahead);
      const float* ahead_slot =
          slots + static_cast<std::size_t>(slot_base[ahead] + band) * kSlotFields;
      __builtin_prefetch(ahead_slot, 1);
      __builtin_prefetch(ahead_slot + kSlotFields - 1, 1);
    }
    const std::uint32_t j = list[k];
    const ProjectedGaussian& g = frame.gaussians[j];
    const float cr = g.colour[0], cg = g.colour[1], cb = g.colour[2], cz = g.depth;
    const float s0 = g.semantic[0], s1 = g.semantic[1], s2 = g.semantic[2];
    const float a = g.a;
    const float min_power = MinPower(g.log_opacity);
    const std::int32_t position = k + 1;

    // Row-blocks no lane of which contributes are skipped, as in ForwardTile (adding their zero
    // terms would change no bit).
    GaussianInTile placed;
    PlaceGaussianInTile(g, bounds, blocks, &placed);
    const float* __restrict du0s = placed.du0;
    const float* __restrict near_du = placed.near_du;

    for (auto& sum : sums) std::fill(sum, sum + kLanes, 0.0f);
    int touched = 0;
    for (int row = placed.row_begin; row < placed.row_end; ++row) {
      if (row_end_max[row] < position) continue;
      const float dv = static_cast<float>(tile_y0 + row) - g.mean_v;
      const float row_power = std::fma(g.b * dv, dv, g.log_opacity);
      if (row_power < min_power) continue;
      for (int block = 0; block < blocks; ++block) {
        if (LanePower(near_du[block], a, row_power) < min_power) continue;
        const int base = row * ts + block * kLanes;
        const float du0 = du0s[block];
        int hits = 0;
#pragma omp simd reduction(+ : hits)
        for (int lane = 0; lane < kLanes; ++lane) {
          const int i = base + lane;
          const float du = du0 + static_cast<float>(lane);
          const float power = LanePower(du, a, row_power);
          const float e = FastExp(power);
          const float alpha = std::min(kMaxAlpha, e);
          // & rather than &&: no branches, so GCC can if-convert and vectorise the loop.
          const bool contributes = (position <= last_end[i]) & (power >= min_power);
          const float inv_one_minus = 1.0f / (1.0f - alpha);
          const float t = transmittance[i] * inv_one_minus;  // T before this Gaussian
          const float gf = grad_r[i] * cr + grad_g[i] * cg + grad_b[i] * cb + grad_depth[i] * cz +
                           grad_s0[i] * s0 + grad_s1[i] * s1 + grad_s2[i] * s2;
          const float w = contributes ? t * alpha : 0.0f;
          const float d_alpha = t * gf - suffix[i] * inv_one_minus;
          const float d_power = (contributes & (e < kMaxAlpha)) ? d_alpha * alpha : 0.0f;
          transmittance[i] = contributes ? t : transmittance[i];
          suffix[i] = std::fma(w, gf, suffix[i]);
          sums[kSumPower][lane] += d_power;
          sums[kSumPowerDu][lane] += d_power * du;
          sums[kSumPowerDv][lane] += d_power * dv;
          sums[kSumPowerDuDu][lane] += d_power * du * du;
          sums[kSumPowerDvDv][lane] += d_power * dv * dv;
          sums[kSumDepth][lane] += w * grad_depth[i];
          sums[kSumColour][lane] += w * grad_r[i];
          sums[kSumColour + 1][lane] += w * grad_g[i];
          sums[kSumColour + 2][lane] += w * grad_b[i];
          sums[kSumSemantic][lane] += w * grad_s0[i];
          sums[kSumSemantic + 1][lane] += w * grad_s1[i];
          sums[kSumSemantic + 2][lane] += w * grad_s2[i];
          sums[kSumWeight][lane] += w;
          hits += contributes ? 1 : 0;
        }
        touched += hits;
        evaluations += kLanes;
      }
    }
    if (touched == 0) continue;
    contributions += static_cast<std::uint64_t>(touched);

    // Lane sums by halving (16 -> 8 -> 4 -> 2 -> 1 per field): vector adds, where a lane-by-lane
    // sum per field would be 16 dependent scalar adds per field for every (Gaussian, tile) pair.
    for (int width = kLanes / 2; width > 0; width /= 2) {
      for (int f = 0; f < kLaneSums; ++f) {
        for (int lane = 0; lane < width; ++lane) sums[f][lane] += sums[f][lane + width];
      }
    }
    float total[kLaneSums];
    for (int f = 0; f < kLaneSums; ++f) total[f] = sums[f][0];
    float* slot = slots + static_cast<std::size_t>(slot_base[j] + band) * kSlotFields;
    slot[kSlotMeanU] += -2.0f * g.a * total[kSumPowerDu];
    slot[kSlotMeanV] += -2.0f * g.b * total[kSumPowerDv];
    slot[kSlotLogScale] += -2.0f * (g.a * total[kSumPowerDuDu] + g.b * total[kSumPowerDvDv]);
    slot[kSlotLogOpacity] += total[kSumPower];
    slot[kSlotDepth] += total[kSumDepth];
    slot[kSlotWeight] += total[kSumWeight];
    for (int c = 0; c < 3; ++c) {
      slot[kSlotColour + c] += total[kSumColour + c];
      slot[kSlotSemantic + c] += total[kSumSemantic + c];
    }
  }
  counters->evaluations += evaluations;
  counters->contributions += contributions;
}

}  // namespace rgbds::raster

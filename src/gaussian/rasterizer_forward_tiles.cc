// Forward compositing of one screen tile (CPU back-end).
//
// Rule, per pixel, over the tile's depth-sorted list: Gaussian i contributes iff its log-alpha
// power_i >= min_power_i (alpha_i >= 1/255 and q_i <= 9); alpha_i = min(0.99, exp(power_i)).
// Before compositing it, the pixel tests T (1 - alpha_i) < 1e-4: if so, Gaussian i is NOT
// composited and the pixel stops (3DGS's rule); otherwise it adds T alpha_i f_i and
// T <- T (1 - alpha_i). The final T is the transmittance after the last composited Gaussian.
#include <algorithm>

#include "rasterizer_tiles.h"

namespace rgbds::raster {

void ForwardTile(const FrameView& frame, int tile, TileWorkspace* workspace,
                 const ForwardTargets& targets, TileCounters* counters) {
  const TileGrid& grid = frame.grid;
  const int ts = grid.tile_size;
  const TileBounds bounds = grid.Bounds(tile);
  const int tile_x0 = bounds.x0, tile_y0 = bounds.y0;
  const int valid_w = bounds.width, valid_h = bounds.height;
  const int blocks = ts / kLanes;

  float* __restrict transmittance = workspace->field[0].data();  // [ts, ts]
  float* __restrict red = workspace->field[1].data();
  float* __restrict green = workspace->field[2].data();
  float* __restrict blue = workspace->field[3].data();
  float* __restrict depth = workspace->field[4].data();
  float* __restrict sem0 = workspace->field[5].data();
  float* __restrict sem1 = workspace->field[6].data();
  float* __restrict sem2 = workspace->field[7].data();
  std::int32_t* __restrict count = workspace->count.data();
  std::int32_t* __restrict last_end = workspace->last_end.data();
  std::int32_t* __restrict alive = workspace->alive.data();

  for (int y = 0; y < ts; ++y) {
    for (int x = 0; x < ts; ++x) {
      const int i = y * ts + x;
      transmittance[i] = 1.0f;
      red[i] = green[i] = blue[i] = depth[i] = sem0[i] = sem1[i] = sem2[i] = 0.0f;
      count[i] = 0;
      last_end[i] = 0;
      alive[i] = (x < valid_w && y < valid_h) ? 1 : 0;
    }
  }
  int alive_pixels = valid_w * valid_h;
  // Live pixels per tile row: a row whose pixels have all stopped is skipped whole.
  int row_alive[kMaxTileSize];
  for (int y = 0; y < ts; ++y) row_alive[y] = y < valid_h ? valid_w : 0;

  const std::uint32_t begin = frame.tile_begin[tile];
  const int list_size = static_cast<int>(frame.tile_begin[tile + 1] - begin);
  const std::uint32_t* list = frame.tile_entries + begin;
  std::uint64_t evaluations = 0;
  // Composited pairs: the sum of the per-pixel counts, taken at the end (a second per-block
  // reduction in the lane loop cost more than this sum).
  std::uint64_t contributions = 0;

  for (int k = 0; k < list_size && alive_pixels > 0; ++k) {
    if (k + kListPrefetch < list_size) PrefetchRecord(frame.gaussians + list[k + kListPrefetch]);
    const ProjectedGaussian& g = frame.gaussians[list[k]];
    const float cr = g.colour[0], cg = g.colour[1], cb = g.colour[2], cz = g.depth;
    const float s0 = g.semantic[0], s1 = g.semantic[1], s2 = g.semantic[2];
    const float a = g.a;
    const float min_power = MinPower(g.log_opacity);
    const std::int32_t position = k + 1;
    // Per block, the du of the lane nearest the centre: a row-block whose nearest lane misses
    // min_power has no contributing lane (NearestLaneDu), so it is skipped without changing a bit.
    GaussianInTile placed;
    PlaceGaussianInTile(g, bounds, blocks, &placed);
    const float* __restrict du0s = placed.du0;
    const float* __restrict near_du = placed.near_du;

    for (int row = placed.row_begin; row < placed.row_end; ++row) {
      if (row_alive[row] == 0) continue;
      const float dv = static_cast<float>(tile_y0 + row) - g.mean_v;
      const float row_power = std::fma(g.b * dv, dv, g.log_opacity);
      if (row_power < min_power) continue;
      for (int block = 0; block < blocks; ++block) {
        if (LanePower(near_du[block], a, row_power) < min_power) continue;
        const int base = row * ts + block * kLanes;
        const float du0 = du0s[block];
        int stops = 0;
#pragma omp simd reduction(+ : stops)
        for (int lane = 0; lane < kLanes; ++lane) {
          const int i = base + lane;
          const float power = LanePower(du0 + static_cast<float>(lane), a, row_power);
          const float alpha = std::min(kMaxAlpha, FastExp(power));
          const float t = transmittance[i];
          const float t_next = t * (1.0f - alpha);
          // & rather than &&: no branches, so GCC can if-convert and vectorise the loop.
          const bool contributes = (alive[i] != 0) & (power >= min_power);
          const bool stop = contributes & (t_next < kMinTransmittance);
          const bool add = contributes & !stop;
          const float w = add ? t * alpha : 0.0f;
          red[i] = std::fma(w, cr, red[i]);
          green[i] = std::fma(w, cg, green[i]);
          blue[i] = std::fma(w, cb, blue[i]);
          depth[i] = std::fma(w, cz, depth[i]);
          sem0[i] = std::fma(w, s0, sem0[i]);
          sem1[i] = std::fma(w, s1, sem1[i]);
          sem2[i] = std::fma(w, s2, sem2[i]);
          transmittance[i] = add ? t_next : t;
          alive[i] = stop ? 0 : alive[i];
          count[i] += add ? 1 : 0;
          last_end[i] = add ? position : last_end[i];
          stops += stop ? 1 : 0;
        }
        alive_pixels -= stops;
        row_alive[row] -= stops;
        evaluations += kLanes;
      }
    }
  }

  const float* bg = frame.background;
  for (int y = 0; y < valid_h; ++y) {
    const std::size_t out = static_cast<std::size_t>(tile_y0 + y) * grid.width + tile_x0;
    for (int x = 0; x < valid_w; ++x) {
      const int i = y * ts + x;
      const float t = transmittance[i];
      targets.rgb[0][out + x] = std::fma(t, bg[0], red[i]);
      targets.rgb[1][out + x] = std::fma(t, bg[1], green[i]);
      targets.rgb[2][out + x] = std::fma(t, bg[2], blue[i]);
      targets.depth[out + x] = depth[i];
      targets.alpha[out + x] = 1.0f - t;
      targets.semantic[0][out + x] = sem0[i];
      targets.semantic[1][out + x] = sem1[i];
      targets.semantic[2][out + x] = sem2[i];
      targets.contributors[out + x] = static_cast<std::uint32_t>(count[i]);
      contributions += static_cast<std::uint64_t>(count[i]);
      targets.final_transmittance[out + x] = t;
      targets.last_end[out + x] = static_cast<std::uint32_t>(last_end[i]);
    }
  }
  counters->evaluations += evaluations;
  counters->contributions += contributions;
}

}  // namespace rgbds::raster

#pragma once

// The CPU back-end of the isotropic Gaussian rasterizer (rasterizer.h).
//
// Projection (per Gaussian, double precision, then stored in float):
//   p_cam = T_cam_world mu, z = p_cam.z, culled unless near < z < far;
//   (u, v) = (fx x / z + cx, fy y / z + cy) (OpenCV: pixel (u, v) samples at integer (u, v));
//   sigma_x = fx r / z, sigma_y = fy r / z, r = exp(log_radius); o = sigmoid(opacity_logit),
//   culled when o < 1/255.
// Per pixel: q = ((u - mu_u) / sigma_x)^2 + ((v - mu_v) / sigma_y)^2,
//   alpha = min(0.99, o exp(-q / 2)); the Gaussian contributes iff alpha >= 1/255 and q <= 9
//   (the 3-sigma support: together q <= min(9, 2 ln(255 o))). Tile lists hold every Gaussian whose
//   bounding box of that ellipse meets the tile, so tiling never changes the image.
// Compositing front to back in z order (ties by index), the 3DGS stop rule: before compositing a
//   contributing Gaussian, if T (1 - alpha) < 1e-4 the pixel stops and that Gaussian is not
//   composited. rgb = sum T_i alpha_i c_i + T_final background, depth = sum T_i alpha_i z_i,
//   alpha = 1 - T_final, semantic = sum T_i alpha_i s_i.
// Colour: 3DGS's real SH basis at the unit direction (mu - camera centre) / |.|, plus 0.5,
//   clamped at >= 0 (zero gradient where clamped).
// Gradients are exact for this rule (zero through alpha where the 0.99 clamp is active).
//
// Work layout: the Gaussians (all, or the candidate rows ForwardCandidates() is given) are
// projected in model-row order into 56-byte records (the model's arrays stream), their depth keys
// radix-sorted once, and the records binned into per-tile lists in depth order (so the lists are
// sorted). The forward pass runs OpenMP over tiles (dynamic schedule, largest first); the
// backward pass over bands of tile rows (dynamic, largest first),
// accumulating screen-space gradients into one slot per (Gaussian, band) it touches, then merges
// each Gaussian's slots in band order. No atomics; results do not depend on the thread count.

#include <cstdint>
#include <vector>

#include "rasterizer_tiles.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

class CpuRasterizer final : public Rasterizer {
 public:
  explicit CpuRasterizer(const RasterizerOptions& options);

  void Forward(const GaussianModel& model, const RenderView& view, RenderOutput* output) override;
  void ForwardCandidates(const GaussianModel& model, const RenderView& view,
                         const std::vector<std::uint32_t>& candidates,
                         RenderOutput* output) override;
  void Backward(const GaussianModel& model, const RenderView& view, const RenderOutput& output,
                const RenderOutputGradients& output_gradients,
                GaussianGradients* gradients) override;
  RasterizerStats stats() const override { return stats_; }

 private:
  // `rows` [count] ascending, or null for every row of the model.
  void Run(const GaussianModel& model, const RenderView& view, const std::uint32_t* rows,
           std::size_t count, RenderOutput* output);
  // The visible candidates' records (in row order), depth keys and tile rectangles.
  void ProjectCandidates(const GaussianModel& model, const RenderView& view,
                         const std::uint32_t* rows, std::size_t row_count);
  // depth_order_: the records by depth (ties by record index).
  void SortRecords(std::size_t row_count);
  // tile_begin_ and the tile entries (in scratch_): per-tile lists of records in depth order.
  void BinTiles();
  // Fills work_order_ with 0..work_size_.size()-1 by descending work_size_ (ties by index).
  void OrderWork();
  void UpdateMemoryStats();

  RasterizerOptions options_;
  int threads_ = 1;
  raster::TileGrid grid_;
  std::size_t visible_ = 0;  // M
  std::size_t pairs_ = 0;

  // A record's tiles, inclusive (x0 > x1 when it covers no pixel).
  struct TileRect {
    std::uint16_t x0, x1, y0, y1;
  };

  std::vector<raster::ProjectedGaussian> projected_;  // [M] in model-row order
  std::vector<TileRect> tile_rect_;                   // [M]
  // [4, N]: the radix sort's keys and values and their ping-pong copies (the candidates' keys
  // before it); after it, the tile lists' record indices [pairs].
  std::vector<std::uint32_t> scratch_;
  std::vector<std::uint32_t> depth_order_;         // [M] record indices by depth
  std::vector<std::uint32_t> tile_begin_;          // [tiles + 1]
  std::vector<std::uint32_t> chunk_cursor_;        // [threads, tiles] binning counts, then cursors
  std::vector<std::uint32_t> histogram_;           // [threads, 2048] radix histograms
  std::vector<std::uint32_t> visible_rows_;        // [M] model rows of the records, ascending
  std::vector<std::size_t> chunk_visible_;         // [threads + 1] offsets into visible_rows_
  std::vector<float> final_transmittance_;         // [H, W]
  std::vector<std::uint32_t> last_end_;            // [H, W]
  std::vector<raster::TileWorkspace> workspaces_;  // [threads]
  std::vector<std::int32_t> slot_base_;            // [M] first slot of Gaussian j minus its band
  std::vector<float> slots_;                       // [S, 12] screen-space gradients
  std::vector<std::size_t> chunk_slots_;           // [threads + 1] slot offsets of the chunks
  // Work units (tiles in Forward(), bands in Backward()) by descending tile-entry count, so that
  // the dynamic schedule hands out the largest first: at coarse levels there are few units (80
  // tiles, 8 bands at 160x120) and in index order the last large one left a thread idle.
  std::vector<int> work_order_;
  std::vector<std::uint32_t> work_size_;

  // Identity of the last Forward(), which Backward() must match.
  const GaussianModel* forward_model_ = nullptr;
  std::size_t forward_size_ = 0;
  RasterizerStats stats_;
};

}  // namespace rgbds

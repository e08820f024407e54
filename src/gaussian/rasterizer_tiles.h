#pragma once

// Private to the CPU back-end: the data the tile kernels share (forward in
// rasterizer_forward_tiles.cc, backward in rasterizer_backward_tiles.cc) and the per-pixel
// arithmetic both must evaluate bit for bit alike, so that the backward pass sees exactly the
// Gaussians the forward pass composited.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#include "rasterizer_math.h"

namespace rgbds::raster {

// Pixels per vector of the compositing loops: a 16-pixel tile row segment.
inline constexpr int kLanes = 16;
// Largest tile side RasterizerOptions::Check() accepts (fixed-size per-row arrays).
inline constexpr int kMaxTileSize = 64;

// One visible Gaussian as the compositing loops read it; stored in depth order, so the per-tile
// lists (indices into this array, ascending) are depth-sorted by construction. 56 bytes: the
// semantic colour is copied in so that the tile loops read one record per Gaussian in list order
// rather than the model's semantic array at random.
struct ProjectedGaussian {
  float mean_u, mean_v;  // projected centre (pixels)
  float a, b;            // -1 / (2 sigma_x^2), -1 / (2 sigma_y^2)
  float log_opacity;     // ln(sigmoid(opacity_logit))
  float depth;           // camera z
  float colour[3];       // SH colour at the view direction, clamped at 0
  float semantic[3];     // the model's semantic colour
  std::uint32_t model_index;
  // Image rows of its pixel rectangle (ScreenExtent), inclusive; row_min > row_max when it
  // covers no pixel. Kept so the tile loops need not recompute the extent per tile.
  std::uint16_t row_min, row_max;
};

// The pixels of one tile: its origin in the image and the part of it inside the image.
struct TileBounds {
  int x0 = 0, y0 = 0;
  int width = 0, height = 0;  // <= tile_size at the right and bottom edges
};

struct TileGrid {
  int width = 0, height = 0;  // image
  int tile_size = 16;
  int tiles_x = 0, tiles_y = 0;
  int tile_count() const { return tiles_x * tiles_y; }
  TileBounds Bounds(int tile) const {
    TileBounds bounds;
    bounds.x0 = (tile % tiles_x) * tile_size;
    bounds.y0 = (tile / tiles_x) * tile_size;
    bounds.width = std::min(tile_size, width - bounds.x0);
    bounds.height = std::min(tile_size, height - bounds.y0);
    return bounds;
  }
};

// What Forward() leaves for the tile kernels and Backward().
struct FrameView {
  TileGrid grid;
  const ProjectedGaussian* gaussians = nullptr;  // [M]
  const std::uint32_t* tile_begin = nullptr;     // [tiles + 1] offsets into tile_entries
  const std::uint32_t* tile_entries = nullptr;   // [pairs] indices into gaussians
  float background[3] = {0.0f, 0.0f, 0.0f};
};

// 64-byte aligned storage for the per-tile pixel state (aligned vector loads).
template <typename T>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() = default;
  template <typename U>
  AlignedAllocator(const AlignedAllocator<U>&) {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64)));
  }
  void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t(64)); }
  template <typename U>
  bool operator==(const AlignedAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const AlignedAllocator<U>&) const {
    return false;
  }
};
template <typename T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

// Per-thread pixel state of one tile, planar [tile_size * tile_size] per field; reused.
struct TileWorkspace {
  // forward: transmittance, rgb, depth, semantic accumulators; backward: transmittance, suffix
  // term and output gradients in the same arrays.
  AlignedVector<float> field[10];
  AlignedVector<std::int32_t> count, last_end, alive;
  void Resize(int tile_size) {
    const std::size_t n = static_cast<std::size_t>(tile_size) * tile_size;
    for (auto& f : field) f.resize(n);
    count.resize(n);
    last_end.resize(n);
    alive.resize(n);
  }
};

// Gradient of one (Gaussian, band of tile rows) pair, in screen space: what the backward tile
// loop accumulates and the final per-Gaussian pass chains to the parameters.
enum SlotField : int {
  kSlotMeanU = 0,                   // dL/d mean_u
  kSlotMeanV,                       // dL/d mean_v
  kSlotLogScale,                    // dL/d log(r / z) (both sigmas scale with r / z)
  kSlotLogOpacity,                  // dL/d ln(o)
  kSlotDepth,                       // dL/d z through the depth output only
  kSlotColour,                      // dL/d colour, 3 values
  kSlotSemantic = kSlotColour + 3,  // dL/d semantic, 3 values
  kSlotWeight = kSlotSemantic + 3,  // sum of the blend weights T alpha (not a gradient)
  kSlotFields,                      // 12 floats
};

// The log-alpha of a Gaussian at a pixel of a tile row: `row_power` = log_opacity + b dv^2 and
// du = du0 + lane. Shared by both passes so they agree bit for bit.
inline float LanePower(float du, float a, float row_power) {
  return std::fma(a * du, du, row_power);
}

// The list of a tile row's lanes where a Gaussian's log-alpha is largest, for skipping rows that
// no lane can reach. For a fixed row the lane power fma(a du, du, row_power) (a < 0) is, in float
// as in exact arithmetic, non-increasing in |du| (rounding is monotone and odd), and du = du0 +
// lane rounds without changing sign, so the largest lane power sits at the lane closest to the
// centre: one of ceil(-du0) - 1 and ceil(-du0), clamped to the tile row. Returns that lane's du
// exactly as the lane loops compute it, so `LanePower(NearestLaneDu(..), a, row_power) <
// min_power` proves that no lane of the row contributes.
inline float NearestLaneDu(float du0) {
  const float first_right = std::ceil(-du0);  // first lane with du >= 0 (exact: integral)
  const float hi = std::min(std::max(first_right, 0.0f), static_cast<float>(kLanes - 1));
  const float lo = std::min(std::max(first_right - 1.0f, 0.0f), static_cast<float>(kLanes - 1));
  const float du_hi = du0 + hi, du_lo = du0 + lo;
  return std::abs(du_lo) < std::abs(du_hi) ? du_lo : du_hi;
}

// Where one Gaussian meets one tile, shared by the forward and backward kernels so that both
// visit exactly the same rows and row-blocks.
struct GaussianInTile {
  int row_begin = 0, row_end = 0;        // tile rows [begin, end) within the Gaussian's row range
  float du0[kMaxTileSize / kLanes];      // per row-block, du of its first lane
  float near_du[kMaxTileSize / kLanes];  // per row-block, du of the lane nearest the centre
};

inline void PlaceGaussianInTile(const ProjectedGaussian& g, const TileBounds& tile, int blocks,
                                GaussianInTile* placed) {
  placed->row_begin = std::max(static_cast<int>(g.row_min), tile.y0) - tile.y0;
  placed->row_end = std::min(static_cast<int>(g.row_max) + 1, tile.y0 + tile.height) - tile.y0;
  for (int block = 0; block < blocks; ++block) {
    placed->du0[block] = static_cast<float>(tile.x0 + block * kLanes) - g.mean_u;
    placed->near_du[block] = NearestLaneDu(placed->du0[block]);
  }
}

// List entries ahead that the tile loops prefetch: a tile's list visits the depth-ordered records
// (and, backward, the gradient slots) at a stride of about tiles / (tiles a Gaussian covers), so
// without this each entry waited on cache misses (a third of the loops' time at 160x120).
inline constexpr int kListPrefetch = 4;

// Both cache lines a record may straddle.
inline void PrefetchRecord(const ProjectedGaussian* record) {
  __builtin_prefetch(record);
  __builtin_prefetch(reinterpret_cast<const char*>(record) + sizeof(ProjectedGaussian) - 1);
}

struct TileCounters {
  std::uint64_t evaluations = 0;    // (Gaussian, pixel) lanes computed
  std::uint64_t contributions = 0;  // of which composited (forward) / differentiated (backward)
};

// Planar image outputs of the forward pass ([H, W] each) and what it keeps for the backward pass.
struct ForwardTargets {
  float* rgb[3];
  float* depth;
  float* alpha;
  float* semantic[3];
  std::uint32_t* contributors;
  float* final_transmittance;  // [H, W] T after the last composited Gaussian
  std::uint32_t* last_end;     // [H, W] 1 + list position of the last composited Gaussian, or 0
};

// Composites tile `tile` front to back.
void ForwardTile(const FrameView& frame, int tile, TileWorkspace* workspace,
                 const ForwardTargets& targets, TileCounters* counters);

// dL/d(outputs) as planar [H, W] planes; nullptr = zero.
struct OutputGradientPlanes {
  const float* rgb[3];
  const float* depth;
  const float* alpha;
  const float* semantic[3];
};

// Back-to-front pass over tile `tile`, adding screen-space gradients of each of its Gaussians
// into slots[slot_base[j] + band][kSlotFields] ([S, 12]).
void BackwardTile(const FrameView& frame, int tile, int band, const float* final_transmittance,
                  const std::uint32_t* last_end, const OutputGradientPlanes& gradients,
                  const std::int32_t* slot_base, float* slots, TileWorkspace* workspace,
                  TileCounters* counters);

}  // namespace rgbds::raster

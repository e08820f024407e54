#pragma once

// Device-side helpers shared by the rasterizer's .cu files (not part of any host interface).

#include <cstdint>

#include "raster_kernels.h"
#include "rasterizer_math.h"

namespace rgbds::cuda::device {

// The pixel rectangle of a stored record: the CPU back-end's RecordRect (the same
// ScreenExtent<float> on the same float fields), used by binning and both tile kernels.
__device__ inline bool RecordRect(const ProjectedRecord& g, int width, int height,
                                  raster::PixelRect* rect) {
  return raster::ScreenExtent<float>(g.mean_u, g.mean_v, g.a, g.b, g.log_opacity, width, height,
                                     rect);
}

// The log-alpha of record g at pixel (x, y) of the tile whose first column is tile_x0, computed
// exactly as the CPU tile loops do (du = (tile_x0 - mean_u) + lane: the CPU's 16-lane blocks start
// at multiples of 16, as these tiles do), so both back-ends make the same compositing decisions.
__device__ inline float PixelPower(const ProjectedRecord& g, int tile_x0, int lane, int y,
                                   float* du_out, float* dv_out) {
  const float dv = static_cast<float>(y) - g.mean_v;
  const float row_power = fmaf(g.b * dv, dv, g.log_opacity);
  const float du = (static_cast<float>(tile_x0) - g.mean_u) + static_cast<float>(lane);
  *du_out = du;
  *dv_out = dv;
  return fmaf(g.a * du, du, row_power);
}

inline int DivideUp(long long n, int block) { return static_cast<int>((n + block - 1) / block); }

}  // namespace rgbds::cuda::device

#pragma once

// The CUDA rasterizer's device-side state and passes (the same rule as the CPU back-end, see
// cpu_rasterizer.h): projection and culling, tile binning with CUB's radix sort of
// (tile, depth) keys, per-tile front-to-back compositing of RGB, depth, alpha and semantic in one
// pass, and the backward pass. Everything takes device pointers; host-side shape checks and the
// uploads of the Rasterizer interface are in cuda_rasterizer.cc, the training loop that keeps the
// model resident is cuda_trainer.cc.
//
// Kernels: raster_project.cu (projection, binning, sort), raster_forward.cu,
// raster_backward.cu. The per-Gaussian maths is rasterizer_math.h, shared with the CPU back-end.

#include <cstddef>
#include <cstdint>

#include "device_array.h"
#include "device_model.h"
#include "rasterizer_math.h"

namespace rgbds::cuda {

// The view in double, as the CPU back-end projects (raster::MakeViewGeometry), with the image
// size and the background colour.
struct RasterView {
  raster::ViewGeometry<double> geometry;
  int width, height;
  float background[3];
};

// Planar outputs in device memory; `contributors` may be null.
struct RenderTargets {
  float* rgb = nullptr;                   // [3, H, W]
  float* depth = nullptr;                 // [H, W]
  float* alpha = nullptr;                 // [H, W]
  float* semantic = nullptr;              // [3, H, W]
  std::uint32_t* contributors = nullptr;  // [H, W]
};

// dL/d(outputs) in device memory; null = zero.
struct OutputGradientsView {
  const float* rgb = nullptr;       // [3, H, W]
  const float* depth = nullptr;     // [H, W]
  const float* alpha = nullptr;     // [H, W]
  const float* semantic = nullptr;  // [3, H, W]
};

// A projected Gaussian as the tile kernels read it (64 bytes).
struct ProjectedRecord {
  float mean_u, mean_v;  // pixels
  float a, b;            // -1 / (2 sigma^2)
  float log_opacity;
  float depth;
  float colour[3];    // SH colour at the view direction, clamped at 0
  float semantic[3];  // the model's semantic colour
  // Its pixel rectangle (ScreenExtent), inclusive; row_min > row_max: empty. Stored so that binning
  // and both tile kernels use the projection's rectangle rather than recomputing it.
  std::int32_t row_min, row_max;
  std::int32_t column_min, column_max;
};

static_assert(sizeof(ProjectedRecord) == 64, "ProjectedRecord is a 64-byte record");

// Per Gaussian, the screen-space sums the backward tile kernel accumulates (atomics), which
// ChainToParameters turns into parameter gradients.
enum ScreenSum : int {
  kSumPower = 0,  // sum dL/dpower
  kSumPowerDu,    // sum dL/dpower du
  kSumPowerDv,
  kSumPowerDuDu,
  kSumPowerDvDv,
  kSumDepth,  // sum T alpha dL/ddepth
  kSumColour,
  kSumSemantic = kSumColour + 3,
  kScreenSums = kSumSemantic + 3,  // 12 floats per Gaussian
};

inline constexpr int kCudaTileSize = 16;  // 16 x 16 pixels, one thread block each

struct RasterCounts {
  std::size_t visible = 0;  // Gaussians that touch at least one tile
  std::size_t pairs = 0;    // (Gaussian, tile) entries
};

// Forward state kept for the backward pass. Buffers are reused across calls; one object is used by
// one host thread at a time. All work runs on the default stream; Forward synchronises once (to
// read the number of tile entries), Backward does not.
class RasterizerState {
 public:
  void Forward(const DeviceModelView& model, const RasterView& view, const RenderTargets& out);
  // Adds dL/d(parameters) into `gradients` (zeroed by the caller).
  void Backward(const DeviceModelView& model, const RasterView& view,
                const OutputGradientsView& output_gradients, const DeviceGradientsView& gradients);

  RasterCounts counts() const { return counts_; }
  std::size_t working_bytes() const;
  int width() const { return width_; }
  int height() const { return height_; }
  int model_count() const { return model_count_; }

 private:
  void ProjectAndBin(const DeviceModelView& model, const RasterView& view);

  int width_ = 0, height_ = 0, tiles_x_ = 0, tiles_y_ = 0, model_count_ = -1;
  RasterCounts counts_;
  DeviceArray<ProjectedRecord> records_;               // [N]
  DeviceArray<std::uint32_t> tiles_touched_;           // [N]
  DeviceArray<std::uint32_t> tile_offsets_;            // [N] inclusive scan of tiles_touched_
  DeviceArray<std::uint32_t> visible_counter_;         // [1]
  DeviceArray<std::uint64_t> keys_, sorted_keys_;      // [pairs] tile << 32 | depth bits
  DeviceArray<std::uint32_t> values_, sorted_values_;  // [pairs] Gaussian index
  DeviceArray<std::uint32_t> tile_ranges_;             // [tiles, 2] begin, end
  DeviceArray<unsigned char> cub_scratch_;             // CUB temporary storage
  DeviceArray<float> final_transmittance_;             // [H, W]
  DeviceArray<std::uint32_t> last_end_;                // [H, W]
  DeviceArray<float> screen_sums_;                     // [N, kScreenSums]
};

}  // namespace rgbds::cuda

// Forward compositing of the CUDA rasterizer: one 16 x 16 thread block per tile, one thread per
// pixel, the tile's depth-sorted list streamed through shared memory in batches of 256 records.
// The rule is the CPU back-end's (rasterizer_forward_tiles.cc) to the bit: the same log-alpha
// (PixelPower), the same min_power test, FastExp, the stop rule T (1 - alpha) < 1e-4 (that Gaussian
// is not composited), and fma accumulation in list order. Outputs are planar; the per-pixel final
// transmittance and 1 + list position of the last composited Gaussian are kept for the backward.
#include "raster_device.cuh"

namespace rgbds::cuda {
namespace {

constexpr int kThreads = kCudaTileSize * kCudaTileSize;

__global__ void __launch_bounds__(kThreads)
    ForwardKernel(const std::uint32_t* tile_ranges,    // [tiles, 2]
                  const std::uint32_t* sorted_values,  // [pairs] Gaussian indices
                  const ProjectedRecord* records,      // [N]
                  int width, int height, int tiles_x, float3 background, RenderTargets out,
                  float* final_transmittance,     // [H, W]
                  std::uint32_t* last_end_image)  // [H, W]
{
  __shared__ ProjectedRecord batch[kThreads];
  const int tile = blockIdx.y * tiles_x + blockIdx.x;
  const int tile_x0 = blockIdx.x * kCudaTileSize;
  const int lane = threadIdx.x;
  const int x = tile_x0 + lane;
  const int y = blockIdx.y * kCudaTileSize + threadIdx.y;
  const int thread = threadIdx.y * kCudaTileSize + threadIdx.x;
  const bool inside = x < width && y < height;
  const std::uint32_t begin = tile_ranges[2 * tile], end = tile_ranges[2 * tile + 1];

  float transmittance = 1.0f;
  float red = 0.0f, green = 0.0f, blue = 0.0f, depth = 0.0f;
  float sem0 = 0.0f, sem1 = 0.0f, sem2 = 0.0f;
  std::uint32_t count = 0, last_end = 0;
  bool done = !inside;

  for (std::uint32_t base = begin; base < end; base += kThreads) {
    // Every pixel of the tile has stopped: the rest of the list changes nothing.
    if (__syncthreads_count(done ? 1 : 0) == kThreads) break;
    const std::uint32_t fetch = base + thread;
    if (fetch < end) batch[thread] = records[sorted_values[fetch]];
    __syncthreads();
    const int batch_size = static_cast<int>(min(end - base, static_cast<std::uint32_t>(kThreads)));
    for (int j = 0; j < batch_size && !done; ++j) {
      const ProjectedRecord& g = batch[j];
      if (y < g.row_min || y > g.row_max) continue;
      float du, dv;
      const float power = device::PixelPower(g, tile_x0, lane, y, &du, &dv);
      if (!(power >= raster::MinPower(g.log_opacity))) continue;
      const float alpha = fminf(raster::kMaxAlpha, raster::FastExp(power));
      const float t_next = transmittance * (1.0f - alpha);
      if (t_next < raster::kMinTransmittance) {
        done = true;
        break;
      }
      const float w = transmittance * alpha;
      red = fmaf(w, g.colour[0], red);
      green = fmaf(w, g.colour[1], green);
      blue = fmaf(w, g.colour[2], blue);
      depth = fmaf(w, g.depth, depth);
      sem0 = fmaf(w, g.semantic[0], sem0);
      sem1 = fmaf(w, g.semantic[1], sem1);
      sem2 = fmaf(w, g.semantic[2], sem2);
      transmittance = t_next;
      ++count;
      last_end = base - begin + static_cast<std::uint32_t>(j) + 1;
    }
    __syncthreads();  // the batch is overwritten next
  }
  if (!inside) return;
  const std::size_t plane = static_cast<std::size_t>(width) * height;
  const std::size_t p = static_cast<std::size_t>(y) * width + x;
  out.rgb[p] = fmaf(transmittance, background.x, red);
  out.rgb[plane + p] = fmaf(transmittance, background.y, green);
  out.rgb[2 * plane + p] = fmaf(transmittance, background.z, blue);
  out.depth[p] = depth;
  out.alpha[p] = 1.0f - transmittance;
  out.semantic[p] = sem0;
  out.semantic[plane + p] = sem1;
  out.semantic[2 * plane + p] = sem2;
  if (out.contributors != nullptr) out.contributors[p] = count;
  final_transmittance[p] = transmittance;
  last_end_image[p] = last_end;
}

}  // namespace

void RasterizerState::Forward(const DeviceModelView& model, const RasterView& view,
                              const RenderTargets& out) {
  ProjectAndBin(model, view);
  const std::size_t pixels = static_cast<std::size_t>(width_) * height_;
  final_transmittance_.Resize(pixels);
  last_end_.Resize(pixels);
  const dim3 grid(tiles_x_, tiles_y_);
  const dim3 block(kCudaTileSize, kCudaTileSize);
  // With no pairs every tile range is empty and the kernel writes the background.
  ForwardKernel<<<grid, block>>>(
      tile_ranges_.data(), sorted_values_.data(), records_.data(), width_, height_, tiles_x_,
      make_float3(view.background[0], view.background[1], view.background[2]), out,
      final_transmittance_.data(), last_end_.data());
  CheckLaunch("ForwardKernel");
}

}  // namespace rgbds::cuda

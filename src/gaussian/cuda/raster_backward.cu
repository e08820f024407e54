// Backward pass of the CUDA rasterizer: the forward rule traversed back to front per tile (the
// CPU back-end's rasterizer_backward_tiles.cc, same per-pixel arithmetic), then one thread per
// Gaussian chains the screen-space sums to the parameters (cpu_rasterizer.cc's Backward tail).
//
// Per pixel, with f_i = (c_i, z_i, s_i) and g = dL/d(rgb, depth, semantic), the suffix
//   R_i = sum_{j > i} T_j alpha_j (g . f_j) + T_final (g_rgb . background - g_alpha)
// gives dL/dalpha_i = T_i (g . f_i) - R_i / (1 - alpha_i). Only list positions up to the pixel's
// last composited Gaussian are visited. The per-Gaussian sums of a warp are reduced with shuffles
// and added to the Gaussian's [kScreenSums] row with one atomicAdd per warp and field, so the sums
// (unlike the CPU's) depend on the order of the atomics: equal to rounding.
#include "raster_device.cuh"

namespace rgbds::cuda {
namespace {

constexpr int kThreads = kCudaTileSize * kCudaTileSize;
constexpr int kBlock = 256;

__device__ inline float ReadOr0(const float* plane, std::size_t p) {
  return plane != nullptr ? plane[p] : 0.0f;
}

__global__ void __launch_bounds__(kThreads)
    BackwardKernel(const std::uint32_t* tile_ranges,    // [tiles, 2]
                   const std::uint32_t* sorted_values,  // [pairs]
                   const ProjectedRecord* records,      // [N]
                   int width, int height, int tiles_x, float3 background,
                   OutputGradientsView gradients,
                   const float* final_transmittance,     // [H, W]
                   const std::uint32_t* last_end_image,  // [H, W]
                   float* screen_sums)                   // [N, kScreenSums]
{
  __shared__ ProjectedRecord batch[kThreads];
  __shared__ std::uint32_t batch_index[kThreads];
  __shared__ std::uint32_t block_max_end;
  const int tile = blockIdx.y * tiles_x + blockIdx.x;
  const int tile_x0 = blockIdx.x * kCudaTileSize;
  const int lane = threadIdx.x;
  const int x = tile_x0 + lane;
  const int y = blockIdx.y * kCudaTileSize + threadIdx.y;
  const int thread = threadIdx.y * kCudaTileSize + threadIdx.x;
  const bool inside = x < width && y < height;
  const std::uint32_t begin = tile_ranges[2 * tile];

  const std::size_t plane = static_cast<std::size_t>(width) * height;
  const std::size_t p = inside ? static_cast<std::size_t>(y) * width + x : 0;
  float transmittance = 1.0f, suffix = 0.0f;
  float grad_r = 0.0f, grad_g = 0.0f, grad_b = 0.0f, grad_depth = 0.0f;
  float grad_s0 = 0.0f, grad_s1 = 0.0f, grad_s2 = 0.0f;
  std::uint32_t last_end = 0;
  if (inside) {
    transmittance = final_transmittance[p];
    grad_r = ReadOr0(gradients.rgb, p);
    grad_g = ReadOr0(gradients.rgb, p + (gradients.rgb != nullptr ? plane : 0));
    grad_b = ReadOr0(gradients.rgb, p + (gradients.rgb != nullptr ? 2 * plane : 0));
    grad_depth = ReadOr0(gradients.depth, p);
    grad_s0 = ReadOr0(gradients.semantic, p);
    grad_s1 = ReadOr0(gradients.semantic, p + (gradients.semantic != nullptr ? plane : 0));
    grad_s2 = ReadOr0(gradients.semantic, p + (gradients.semantic != nullptr ? 2 * plane : 0));
    suffix = transmittance * (grad_r * background.x + grad_g * background.y +
                              grad_b * background.z - ReadOr0(gradients.alpha, p));
    last_end = last_end_image[p];
  }
  if (thread == 0) block_max_end = 0;
  __syncthreads();
  atomicMax(&block_max_end, last_end);
  __syncthreads();
  const std::uint32_t max_end = block_max_end;
  const unsigned warp_lane = thread % 32;

  // List positions [batch_begin, batch_end) per batch, from the back.
  for (std::uint32_t batch_end = max_end; batch_end > 0;) {
    const std::uint32_t batch_begin =
        batch_end > static_cast<std::uint32_t>(kThreads) ? batch_end - kThreads : 0;
    const std::uint32_t fetch = batch_begin + thread;
    if (fetch < batch_end) {
      const std::uint32_t index = sorted_values[begin + fetch];
      batch_index[thread] = index;
      batch[thread] = records[index];
    }
    __syncthreads();
    for (int j = static_cast<int>(batch_end - batch_begin) - 1; j >= 0; --j) {
      const ProjectedRecord& g = batch[j];
      const std::uint32_t position = batch_begin + static_cast<std::uint32_t>(j) + 1;
      float du = 0.0f, dv = 0.0f;
      bool contributes = inside && position <= last_end && y >= g.row_min && y <= g.row_max;
      float power = 0.0f;
      if (contributes) {
        power = device::PixelPower(g, tile_x0, lane, y, &du, &dv);
        contributes = power >= raster::MinPower(g.log_opacity);
      }
      float sums[kScreenSums];
      for (float& s : sums) s = 0.0f;
      if (contributes) {
        const float e = raster::FastExp(power);
        const float alpha = fminf(raster::kMaxAlpha, e);
        const float inv_one_minus = 1.0f / (1.0f - alpha);
        const float t = transmittance * inv_one_minus;  // T before this Gaussian
        const float gf = grad_r * g.colour[0] + grad_g * g.colour[1] + grad_b * g.colour[2] +
                         grad_depth * g.depth + grad_s0 * g.semantic[0] + grad_s1 * g.semantic[1] +
                         grad_s2 * g.semantic[2];
        const float w = t * alpha;
        const float d_alpha = t * gf - suffix * inv_one_minus;
        const float d_power = e < raster::kMaxAlpha ? d_alpha * alpha : 0.0f;
        transmittance = t;
        suffix = fmaf(w, gf, suffix);
        sums[kSumPower] = d_power;
        sums[kSumPowerDu] = d_power * du;
        sums[kSumPowerDv] = d_power * dv;
        sums[kSumPowerDuDu] = d_power * du * du;
        sums[kSumPowerDvDv] = d_power * dv * dv;
        sums[kSumDepth] = w * grad_depth;
        sums[kSumColour] = w * grad_r;
        sums[kSumColour + 1] = w * grad_g;
        sums[kSumColour + 2] = w * grad_b;
        sums[kSumSemantic] = w * grad_s0;
        sums[kSumSemantic + 1] = w * grad_s1;
        sums[kSumSemantic + 2] = w * grad_s2;
      }
      // Warp-uniform: skip the reduction where no pixel of this warp saw the Gaussian.
      if (__ballot_sync(0xffffffffu, contributes) == 0) continue;
      for (int f = 0; f < kScreenSums; ++f) {
        float value = sums[f];
        for (int offset = 16; offset > 0; offset /= 2) {
          value += __shfl_down_sync(0xffffffffu, value, offset);
        }
        sums[f] = value;
      }
      if (warp_lane == 0) {
        float* row = screen_sums + static_cast<std::size_t>(batch_index[j]) * kScreenSums;
        for (int f = 0; f < kScreenSums; ++f) atomicAdd(row + f, sums[f]);
      }
    }
    __syncthreads();  // the batch is overwritten next
    batch_end = batch_begin;
  }
}

// Screen-space sums of Gaussian i to its parameters, in double as the CPU back-end.
__global__ void ChainToParametersKernel(DeviceModelView model, RasterView view,
                                        const ProjectedRecord* records,      // [N]
                                        const std::uint32_t* tiles_touched,  // [N]
                                        const float* screen_sums,            // [N, kScreenSums]
                                        DeviceGradientsView gradients) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= model.count || tiles_touched[i] == 0) return;
  const ProjectedRecord g = records[i];
  const float* s = screen_sums + static_cast<std::size_t>(i) * kScreenSums;
  // The CPU's slot fields, from the sums (rasterizer_backward_tiles.cc).
  const double d_u = -2.0f * g.a * s[kSumPowerDu];
  const double d_v = -2.0f * g.b * s[kSumPowerDv];
  const double d_log_scale = -2.0f * (g.a * s[kSumPowerDuDu] + g.b * s[kSumPowerDvDv]);
  const double d_log_opacity = s[kSumPower];
  const double d_depth = s[kSumDepth];

  raster::ScreenGradient<double> screen;
  screen.mean_u = d_u;
  screen.mean_v = d_v;
  screen.log_scale = d_log_scale;
  screen.log_opacity = d_log_opacity;
  screen.depth = d_depth;
  for (int c = 0; c < 3; ++c) {
    screen.colour[c] = s[kSumColour + c];
    screen.semantic[c] = s[kSumSemantic + c];
  }
  const int coefficients = (model.sh_degree + 1) * (model.sh_degree + 1);
  const std::size_t rest_stride = 3 * static_cast<std::size_t>(coefficients - 1);
  const raster::ShRow<float> sh{model.sh_degree, model.sh_dc + 3 * static_cast<std::size_t>(i),
                                model.sh_rest + rest_stride * static_cast<std::size_t>(i)};
  const raster::Vec3<double> mu(model.position_x[i], model.position_y[i], model.position_z[i]);
  const raster::ParameterGradient<double> chained = raster::ChainToParameters<double, float>(
      view.geometry, mu, model.opacity_logit[i], sh, screen,
      gradients.sh_rest + rest_stride * static_cast<std::size_t>(i));
  gradients.position_x[i] += static_cast<float>(chained.position.x);
  gradients.position_y[i] += static_cast<float>(chained.position.y);
  gradients.position_z[i] += static_cast<float>(chained.position.z);
  gradients.log_radius[i] += static_cast<float>(chained.log_radius);
  gradients.opacity_logit[i] += static_cast<float>(chained.opacity_logit);
  for (int c = 0; c < 3; ++c) {
    gradients.sh_dc[3 * static_cast<std::size_t>(i) + c] += static_cast<float>(chained.sh_dc[c]);
    gradients.semantic[3 * static_cast<std::size_t>(i) + c] +=
        static_cast<float>(chained.semantic[c]);
  }
}

}  // namespace

void RasterizerState::Backward(const DeviceModelView& model, const RasterView& view,
                               const OutputGradientsView& output_gradients,
                               const DeviceGradientsView& gradients) {
  const int n = model.count;
  if (n == 0) return;
  screen_sums_.Resize(static_cast<std::size_t>(n) * kScreenSums);
  screen_sums_.Zero();
  if (counts_.pairs > 0) {
    const dim3 grid(tiles_x_, tiles_y_);
    const dim3 block(kCudaTileSize, kCudaTileSize);
    BackwardKernel<<<grid, block>>>(
        tile_ranges_.data(), sorted_values_.data(), records_.data(), width_, height_, tiles_x_,
        make_float3(view.background[0], view.background[1], view.background[2]), output_gradients,
        final_transmittance_.data(), last_end_.data(), screen_sums_.data());
    CheckLaunch("BackwardKernel");
  }
  ChainToParametersKernel<<<device::DivideUp(n, kBlock), kBlock>>>(
      model, view, records_.data(), tiles_touched_.data(), screen_sums_.data(), gradients);
  CheckLaunch("ChainToParametersKernel");
}

}  // namespace rgbds::cuda

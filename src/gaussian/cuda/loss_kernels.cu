#include "loss_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "cuda_runtime.h"
#include "rgbds/core/error.h"

// Layout of the work (every buffer planar, channel-major like the images):
//
// * L1 and depth: one grid-stride pass of a fixed grid (kReduceThreads threads per block, at most
//   kMaxReduceBlocks blocks) writes each block's double sum into a segment of the block-sum
//   array and, for L1, the gradient at once. The depth gradient needs the valid count first, so
//   it is a second pass that reads the reduced count from device memory.
// * SSIM: two tiled kernels with a 32 x 16 pixel output tile per block of 32 x 8 threads (each
//   thread two rows). The forward kernel stages rendered and target over the tile plus the
//   window radius (42 x 26, zero outside the image, i.e. the zero padding) in shared memory,
//   filters the five moment inputs (x, y, x^2, y^2, x y) horizontally into 5 x 26 x 32 rows,
//   then vertically at its 32 x 16 pixels, evaluates the SSIM map and the partial derivatives
//   dS/dm_x, dS/de_xx, dS/de_xy, writes those to global memory ([3, C, H, W]) and its block's
//   double sum of the map. The backward kernel stages the three partial images over the same
//   halo, filters them horizontally then vertically (the adjoint of the zero-padded filter is
//   the same filter, G being symmetric) and adds the chain rule into the gradient. Filter order
//   (horizontal, then vertical, taps in increasing order) and every expression are those of
//   SsimEvaluator in losses.cc.
// * Last, one block per segment sums the block sums in a fixed order, and one thread combines the
//   sums into DeviceLossTerms the way TrainingLoss::Evaluate does.

namespace rgbds::cuda {
namespace {

constexpr int kReduceThreads = 256;
constexpr int kMaxReduceBlocks = 1024;

constexpr int kRadius = 5;  // SsimEvaluator::kWindowRadius
constexpr int kTaps = 2 * kRadius + 1;
constexpr double kWindowSigma = 1.5;  // SsimEvaluator::kWindowSigma
constexpr float kC1 = static_cast<float>(0.01 * 0.01);
constexpr float kC2 = static_cast<float>(0.03 * 0.03);

constexpr int kSsimTileWidth = 32;  // one warp per tile row: conflict-free shared reads
constexpr int kSsimTileHeight = 16;
constexpr int kSsimBlockRows = 8;  // thread rows; each thread computes two tile rows
constexpr int kSsimThreads = kSsimTileWidth * kSsimBlockRows;
constexpr int kHaloWidth = kSsimTileWidth + 2 * kRadius;
constexpr int kHaloHeight = kSsimTileHeight + 2 * kRadius;
static_assert(kSsimThreads == kReduceThreads, "the SSIM kernels use the block sum of 256 threads");

// Segments of the block-sum array, one per summed quantity of the training loss.
enum SumIndex : int {
  kSumRgbL1 = 0,
  kSumRgbSsim,
  kSumDepth,
  kSumDepthCount,
  kSumSemanticL1,
  kSumSemanticSsim,
  kSumCount,
};

struct SumSegments {
  int offset[kSumCount] = {};
  int count[kSumCount] = {};
};

// The normalised 1-D Gaussian of SsimEvaluator, computed the same way (double, then float).
struct SsimTaps {
  float weight[kTaps];
};

SsimTaps MakeSsimTaps() {
  double weights[kTaps];
  double total = 0.0;
  for (int k = 0; k < kTaps; ++k) {
    const double offset = k - kRadius;
    weights[k] = std::exp(-offset * offset / (2.0 * kWindowSigma * kWindowSigma));
    total += weights[k];
  }
  SsimTaps taps{};
  for (int k = 0; k < kTaps; ++k) taps.weight[k] = static_cast<float>(weights[k] / total);
  return taps;
}

// The subgradient of |d| chosen at d = 0 is 0, as in losses.cc.
__device__ __forceinline__ float Sign(float value) {
  return static_cast<float>((value > 0.0f) - (value < 0.0f));
}

__device__ __forceinline__ bool ValidDepth(float target) {
  return isfinite(target) && target > 0.0f;
}

// Fixed-order tree sum over a block of kThreads threads (threads numbered x fastest); every thread
// must call it. The result is returned to every thread.
template <int kThreads>
__device__ double BlockSum(double value, double* shared) {
  const int thread = threadIdx.y * blockDim.x + threadIdx.x;
  shared[thread] = value;
  __syncthreads();
  for (int stride = kThreads / 2; stride > 0; stride /= 2) {
    if (thread < stride) shared[thread] += shared[thread + stride];
    __syncthreads();
  }
  return shared[0];
}

__device__ __forceinline__ int LinearBlockIndex() {
  return (blockIdx.z * gridDim.y + blockIdx.y) * gridDim.x + blockIdx.x;
}

__global__ void __launch_bounds__(kReduceThreads)
    L1Kernel(const float* __restrict__ a,  // [n]
             const float* __restrict__ b,  // [n]
             std::size_t n, float gradient_scale,
             float* __restrict__ grad,           // [n] or null
             double* __restrict__ block_sums) {  // [gridDim.x]
  __shared__ double reduction[kReduceThreads];
  double sum = 0.0;
  const std::size_t stride = static_cast<std::size_t>(gridDim.x) * kReduceThreads;
  for (std::size_t i = static_cast<std::size_t>(blockIdx.x) * kReduceThreads + threadIdx.x; i < n;
       i += stride) {
    const float difference = a[i] - b[i];
    sum += fabsf(difference);
    if (grad != nullptr) grad[i] = gradient_scale * Sign(difference);
  }
  const double block_sum = BlockSum<kReduceThreads>(sum, reduction);
  if (threadIdx.x == 0) block_sums[blockIdx.x] = block_sum;
}

__global__ void __launch_bounds__(kReduceThreads)
    DepthSumKernel(const float* __restrict__ rendered,  // [n]
                   const float* __restrict__ target,    // [n]
                   std::size_t n,
                   double* __restrict__ block_sums,      // [gridDim.x] sum of |r - t| over valid
                   double* __restrict__ block_counts) {  // [gridDim.x] valid pixels (exact)
  __shared__ double reduction[kReduceThreads];
  double sum = 0.0;
  double count = 0.0;
  const std::size_t stride = static_cast<std::size_t>(gridDim.x) * kReduceThreads;
  for (std::size_t i = static_cast<std::size_t>(blockIdx.x) * kReduceThreads + threadIdx.x; i < n;
       i += stride) {
    const float t = target[i];
    if (!ValidDepth(t)) continue;
    sum += fabsf(rendered[i] - t);
    count += 1.0;
  }
  const double block_sum = BlockSum<kReduceThreads>(sum, reduction);
  if (threadIdx.x == 0) block_sums[blockIdx.x] = block_sum;
  __syncthreads();  // every thread has read the first result from `reduction`
  const double block_count = BlockSum<kReduceThreads>(count, reduction);
  if (threadIdx.x == 0) block_counts[blockIdx.x] = block_count;
}

__global__ void __launch_bounds__(kReduceThreads)
    DepthGradientKernel(const float* __restrict__ rendered,  // [n]
                        const float* __restrict__ target,    // [n]
                        std::size_t n, float weight,
                        const double* __restrict__ valid_count,  // [1] reduced by SumSegmentsKernel
                        float* __restrict__ grad) {              // [n]
  const auto valid = static_cast<unsigned long long>(*valid_count);
  // As DepthL1Loss: weight / float(valid); no valid pixel leaves the gradient zero.
  const float scale = valid > 0 ? weight / static_cast<float>(valid) : 0.0f;
  const std::size_t stride = static_cast<std::size_t>(gridDim.x) * kReduceThreads;
  for (std::size_t i = static_cast<std::size_t>(blockIdx.x) * kReduceThreads + threadIdx.x; i < n;
       i += stride) {
    const float t = target[i];
    grad[i] = ValidDepth(t) ? scale * Sign(rendered[i] - t) : 0.0f;
  }
}

// One block per SSIM tile of one channel (blockIdx.z). `partials` null: forward only, and the
// map is evaluated as SsimEvaluator's forward-only path writes it, (A B) / (C D); otherwise as
// its backward path, A B (1 / (C D)).
__global__ void __launch_bounds__(kSsimThreads)
    SsimForwardKernel(int width, int height, SsimTaps taps,
                      const float* __restrict__ rendered,  // [C, H, W]
                      const float* __restrict__ target,    // [C, H, W]
                      float* __restrict__ partials,        // [3, C, H, W] or null
                      double* __restrict__ block_sums) {   // [C, tiles_y, tiles_x]
  __shared__ float halo_x[kHaloHeight][kHaloWidth];        // rendered around the tile, 0 outside
  __shared__ float halo_y[kHaloHeight][kHaloWidth];        // target likewise
  // Horizontally filtered x, y, x^2, y^2, x y at the tile's columns, every halo row.
  __shared__ float filtered[5][kHaloHeight][kSsimTileWidth];
  __shared__ double reduction[kSsimThreads];

  const int channels = gridDim.z;
  const int channel = blockIdx.z;
  const std::size_t plane = static_cast<std::size_t>(width) * height;
  const float* x_plane = rendered + channel * plane;
  const float* y_plane = target + channel * plane;
  const int tile_x = blockIdx.x * kSsimTileWidth;
  const int tile_y = blockIdx.y * kSsimTileHeight;
  const int thread = threadIdx.y * kSsimTileWidth + threadIdx.x;

  for (int i = thread; i < kHaloHeight * kHaloWidth; i += kSsimThreads) {
    const int row = i / kHaloWidth;
    const int column = i % kHaloWidth;
    const int y = tile_y - kRadius + row;
    const int x = tile_x - kRadius + column;
    float x_value = 0.0f;
    float y_value = 0.0f;
    if (x >= 0 && x < width && y >= 0 && y < height) {
      const std::size_t offset = static_cast<std::size_t>(y) * width + x;
      x_value = x_plane[offset];
      y_value = y_plane[offset];
    }
    halo_x[row][column] = x_value;
    halo_y[row][column] = y_value;
  }
  __syncthreads();

  // Output column j of halo row r reads halo columns j .. j + 2 kRadius, i.e. image columns
  // tile_x + j - kRadius .. tile_x + j + kRadius: FilterPaddedRow's taps in its order.
  for (int i = thread; i < kHaloHeight * kSsimTileWidth; i += kSsimThreads) {
    const int row = i / kSsimTileWidth;
    const int column = i % kSsimTileWidth;
    float m_x = 0.0f, m_y = 0.0f, e_xx = 0.0f, e_yy = 0.0f, e_xy = 0.0f;
    for (int k = 0; k < kTaps; ++k) {
      const float tap = taps.weight[k];
      const float xv = halo_x[row][column + k];
      const float yv = halo_y[row][column + k];
      m_x += tap * xv;
      m_y += tap * yv;
      e_xx += tap * (xv * xv);
      e_yy += tap * (yv * yv);
      e_xy += tap * (xv * yv);
    }
    filtered[0][row][column] = m_x;
    filtered[1][row][column] = m_y;
    filtered[2][row][column] = e_xx;
    filtered[3][row][column] = e_yy;
    filtered[4][row][column] = e_xy;
  }
  __syncthreads();

  double ssim_sum = 0.0;
  const int x = tile_x + threadIdx.x;
  for (int tile_row = threadIdx.y; tile_row < kSsimTileHeight; tile_row += kSsimBlockRows) {
    const int y = tile_y + tile_row;
    if (x >= width || y >= height) continue;
    // Tile row i reads halo rows i .. i + 2 kRadius (image rows y - kRadius .. y + kRadius); rows
    // outside the image hold exact zeros, so they add nothing, as FilterRingColumn skips them.
    float mx = 0.0f, my = 0.0f, exx = 0.0f, eyy = 0.0f, exy = 0.0f;
    for (int k = 0; k < kTaps; ++k) {
      const float tap = taps.weight[k];
      mx += tap * filtered[0][tile_row + k][threadIdx.x];
      my += tap * filtered[1][tile_row + k][threadIdx.x];
      exx += tap * filtered[2][tile_row + k][threadIdx.x];
      eyy += tap * filtered[3][tile_row + k][threadIdx.x];
      exy += tap * filtered[4][tile_row + k][threadIdx.x];
    }
    const float mxy = mx * my;
    const float a = 2.0f * mxy + kC1;
    const float b = 2.0f * (exy - mxy) + kC2;
    const float cc = mx * mx + my * my + kC1;
    const float d = (exx - mx * mx) + (eyy - my * my) + kC2;
    if (partials == nullptr) {
      ssim_sum += (a * b) / (cc * d);
      continue;
    }
    const float inv_cd = 1.0f / (cc * d);
    const float s = a * b * inv_cd;
    ssim_sum += s;
    const std::size_t pixel = static_cast<std::size_t>(y) * width + x;
    const std::size_t partial_stride = channels * plane;
    float* d_mx = partials + channel * plane;
    d_mx[pixel] = (2.0f * my * (b - a) - 2.0f * mx * s * (d - cc)) * inv_cd;
    d_mx[partial_stride + pixel] = -s / d;                 // dS/de_xx
    d_mx[2 * partial_stride + pixel] = 2.0f * a * inv_cd;  // dS/de_xy
  }
  const double block_sum = BlockSum<kSsimThreads>(ssim_sum, reduction);
  if (thread == 0) block_sums[LinearBlockIndex()] = block_sum;
}

// grad [C, H, W] += scale (F(dS/dm_x) + 2 x F(dS/de_xx) + y F(dS/de_xy)), the tiles as above.
__global__ void __launch_bounds__(kSsimThreads)
    SsimBackwardKernel(int width, int height, SsimTaps taps, float gradient_scale,
                       const float* __restrict__ rendered,  // [C, H, W]
                       const float* __restrict__ target,    // [C, H, W]
                       const float* __restrict__ partials,  // [3, C, H, W]
                       float* __restrict__ grad) {          // [C, H, W]
  __shared__ float halo[3][kHaloHeight][kHaloWidth];  // the partials around the tile, 0 outside
  __shared__ float filtered[3][kHaloHeight][kSsimTileWidth];

  const int channels = gridDim.z;
  const int channel = blockIdx.z;
  const std::size_t plane = static_cast<std::size_t>(width) * height;
  const std::size_t partial_stride = channels * plane;
  const float* partial_plane = partials + channel * plane;
  const int tile_x = blockIdx.x * kSsimTileWidth;
  const int tile_y = blockIdx.y * kSsimTileHeight;
  const int thread = threadIdx.y * kSsimTileWidth + threadIdx.x;

  for (int i = thread; i < kHaloHeight * kHaloWidth; i += kSsimThreads) {
    const int row = i / kHaloWidth;
    const int column = i % kHaloWidth;
    const int y = tile_y - kRadius + row;
    const int x = tile_x - kRadius + column;
    float values[3] = {0.0f, 0.0f, 0.0f};
    if (x >= 0 && x < width && y >= 0 && y < height) {
      const std::size_t pixel = static_cast<std::size_t>(y) * width + x;
      for (int m = 0; m < 3; ++m) values[m] = partial_plane[m * partial_stride + pixel];
    }
    for (int m = 0; m < 3; ++m) halo[m][row][column] = values[m];
  }
  __syncthreads();

  for (int i = thread; i < kHaloHeight * kSsimTileWidth; i += kSsimThreads) {
    const int row = i / kSsimTileWidth;
    const int column = i % kSsimTileWidth;
    float sums[3] = {0.0f, 0.0f, 0.0f};
    for (int k = 0; k < kTaps; ++k) {
      const float tap = taps.weight[k];
      for (int m = 0; m < 3; ++m) sums[m] += tap * halo[m][row][column + k];
    }
    for (int m = 0; m < 3; ++m) filtered[m][row][column] = sums[m];
  }
  __syncthreads();

  const int x = tile_x + threadIdx.x;
  if (x >= width) return;  // no barrier follows
  for (int tile_row = threadIdx.y; tile_row < kSsimTileHeight; tile_row += kSsimBlockRows) {
    const int y = tile_y + tile_row;
    if (y >= height) break;
    float f_mx = 0.0f, f_exx = 0.0f, f_exy = 0.0f;
    for (int k = 0; k < kTaps; ++k) {
      const float tap = taps.weight[k];
      f_mx += tap * filtered[0][tile_row + k][threadIdx.x];
      f_exx += tap * filtered[1][tile_row + k][threadIdx.x];
      f_exy += tap * filtered[2][tile_row + k][threadIdx.x];
    }
    const std::size_t index = channel * plane + static_cast<std::size_t>(y) * width + x;
    grad[index] += gradient_scale * (f_mx + 2.0f * rendered[index] * f_exx + target[index] * f_exy);
  }
}

// One block per segment: sums[s] = the fixed-order sum of block_sums[offset[s] ..][.. count[s]].
__global__ void __launch_bounds__(kReduceThreads)
    SumSegmentsKernel(const double* __restrict__ block_sums,  // [sum of the segment counts]
                      SumSegments segments,
                      double* __restrict__ sums) {  // [gridDim.x]
  __shared__ double reduction[kReduceThreads];
  const double* segment = block_sums + segments.offset[blockIdx.x];
  const int count = segments.count[blockIdx.x];
  double sum = 0.0;
  for (int i = threadIdx.x; i < count; i += kReduceThreads) sum += segment[i];
  const double total = BlockSum<kReduceThreads>(sum, reduction);
  if (threadIdx.x == 0) sums[blockIdx.x] = total;
}

// TrainingLoss::Evaluate's combination of the sums (one thread).
__global__ void CombineTermsKernel(const double* __restrict__ sums,  // [kSumCount]
                                   DeviceLossOptions options, bool depth_on, bool semantic_on,
                                   double colour_count,       // 3 H W
                                   DeviceLossTerms* terms) {  // [1]
  DeviceLossTerms result;
  const double lambda_r = options.rgb_ssim_lambda;
  result.rgb_l1 = sums[kSumRgbL1] / colour_count;
  result.rgb_ssim = sums[kSumRgbSsim] / colour_count;
  result.rgb = (1.0 - lambda_r) * result.rgb_l1 + lambda_r * (1.0 - result.rgb_ssim);
  result.total = result.rgb;
  if (depth_on) {
    result.depth_valid_count = static_cast<std::size_t>(sums[kSumDepthCount]);
    if (result.depth_valid_count > 0) {
      result.depth = sums[kSumDepth] / static_cast<double>(result.depth_valid_count);
    }
    result.total += options.depth_weight * result.depth;
  }
  if (semantic_on) {
    const double lambda_s = options.semantic_ssim_lambda;
    result.semantic_l1 = sums[kSumSemanticL1] / colour_count;
    result.semantic_ssim = sums[kSumSemanticSsim] / colour_count;
    result.semantic =
        (1.0 - lambda_s) * result.semantic_l1 + lambda_s * (1.0 - result.semantic_ssim);
    result.total += options.semantic_weight * result.semantic;
  }
  *terms = result;
}

int ReduceBlocks(std::size_t n) {
  const std::size_t blocks = (n + kReduceThreads - 1) / kReduceThreads;
  return static_cast<int>(std::clamp<std::size_t>(blocks, 1, kMaxReduceBlocks));
}

dim3 SsimGrid(int width, int height, int channels) {
  return dim3((width + kSsimTileWidth - 1) / kSsimTileWidth,
              (height + kSsimTileHeight - 1) / kSsimTileHeight, channels);
}

int SsimBlocks(int width, int height, int channels) {
  const dim3 grid = SsimGrid(width, height, channels);
  return static_cast<int>(grid.x * grid.y * grid.z);
}

void LaunchL1(const float* a, const float* b, std::size_t n, float weight, float* grad,
              double* block_sums) {
  // As L1Loss: the scale is weight / float(n), then one product per element.
  const float gradient_scale = weight / static_cast<float>(n);
  L1Kernel<<<ReduceBlocks(n), kReduceThreads>>>(a, b, n, gradient_scale, grad, block_sums);
  CheckLaunch("L1Kernel");
}

void LaunchDepthSums(const float* rendered, const float* target, std::size_t n, double* block_sums,
                     double* block_counts) {
  DepthSumKernel<<<ReduceBlocks(n), kReduceThreads>>>(rendered, target, n, block_sums,
                                                      block_counts);
  CheckLaunch("DepthSumKernel");
}

void LaunchDepthGradient(const float* rendered, const float* target, std::size_t n, float weight,
                         const double* valid_count, float* grad) {
  DepthGradientKernel<<<ReduceBlocks(n), kReduceThreads>>>(rendered, target, n, weight, valid_count,
                                                           grad);
  CheckLaunch("DepthGradientKernel");
}

// Mean-SSIM block sums into block_sums [SsimBlocks(...)] and, when grad is not null and weight is
// not zero, grad += weight * d(mean SSIM)/d(rendered) through partials [3, C, H, W].
void LaunchSsim(int width, int height, int channels, const float* rendered, const float* target,
                float weight, float* grad, float* partials, double* block_sums) {
  static const SsimTaps taps = MakeSsimTaps();
  const bool backward = grad != nullptr && weight != 0.0f;
  const dim3 grid = SsimGrid(width, height, channels);
  const dim3 block(kSsimTileWidth, kSsimBlockRows);
  SsimForwardKernel<<<grid, block>>>(width, height, taps, rendered, target,
                                     backward ? partials : nullptr, block_sums);
  CheckLaunch("SsimForwardKernel");
  if (!backward) return;
  // As SsimEvaluator: weight / float(C H W), one product per element.
  const std::size_t count = static_cast<std::size_t>(width) * height * channels;
  const float gradient_scale = weight / static_cast<float>(count);
  SsimBackwardKernel<<<grid, block>>>(width, height, taps, gradient_scale, rendered, target,
                                      partials, grad);
  CheckLaunch("SsimBackwardKernel");
}

void LaunchSumSegments(const double* block_sums, const SumSegments& segments, int segment_count,
                       double* sums) {
  SumSegmentsKernel<<<segment_count, kReduceThreads>>>(block_sums, segments, sums);
  CheckLaunch("SumSegmentsKernel");
}

// One segment at offset 0 of `block_sums`, summed and copied to the host.
double SumToHost(const DeviceArray<double>& block_sums, int count) {
  SumSegments segments;
  segments.count[0] = count;
  DeviceArray<double> sum(1);
  LaunchSumSegments(block_sums.data(), segments, 1, sum.data());
  return sum.Download()[0];
}

void CheckImageSize(int width, int height, const char* what) {
  RGBDS_CHECK(width > 0 && height > 0, "{}: image is {}x{}, expected a positive size", what, width,
              height);
}

}  // namespace

void DeviceLossOptions::Check() const {
  RGBDS_CHECK(rgb_ssim_lambda >= 0.0f && rgb_ssim_lambda <= 1.0f,
              "DeviceLossOptions.rgb_ssim_lambda is {}, expected a value in [0, 1]",
              rgb_ssim_lambda);
  RGBDS_CHECK(semantic_ssim_lambda >= 0.0f && semantic_ssim_lambda <= 1.0f,
              "DeviceLossOptions.semantic_ssim_lambda is {}, expected a value in [0, 1]",
              semantic_ssim_lambda);
  RGBDS_CHECK(std::isfinite(depth_weight) && depth_weight >= 0.0f,
              "DeviceLossOptions.depth_weight is {}, expected a finite value >= 0", depth_weight);
  RGBDS_CHECK(std::isfinite(semantic_weight) && semantic_weight >= 0.0f,
              "DeviceLossOptions.semantic_weight is {}, expected a finite value >= 0",
              semantic_weight);
}

namespace {

DeviceLossOptions Checked(const DeviceLossOptions& options) {
  options.Check();
  return options;
}

}  // namespace

DeviceTrainingLoss::DeviceTrainingLoss(const DeviceLossOptions& options)
    : options_(Checked(options)) {}

void DeviceTrainingLoss::Evaluate(int width, int height, const float* rendered_rgb,
                                  const float* rendered_depth, const float* rendered_semantic,
                                  const float* target_rgb, const float* target_depth,
                                  const float* target_semantic, float* grad_rgb, float* grad_depth,
                                  float* grad_semantic) {
  CheckImageSize(width, height, "device training loss");
  RGBDS_CHECK(rendered_rgb != nullptr && target_rgb != nullptr,
              "device training loss: the rendered and target colour images are required");
  const bool depth_on = options_.use_depth && target_depth != nullptr;
  const bool semantic_on = options_.use_semantic && target_semantic != nullptr;
  RGBDS_CHECK(!depth_on || rendered_depth != nullptr,
              "device training loss: the depth term is on but the rendered depth is missing");
  RGBDS_CHECK(!semantic_on || rendered_semantic != nullptr,
              "device training loss: the semantic term is on but the rendered semantic image is "
              "missing");
  depth_on_ = depth_on;
  semantic_on_ = semantic_on;

  const std::size_t plane = static_cast<std::size_t>(width) * height;
  const std::size_t colour_count = 3 * plane;  // [3, H, W]
  SumSegments segments;
  segments.count[kSumRgbL1] = ReduceBlocks(colour_count);
  segments.count[kSumRgbSsim] = SsimBlocks(width, height, 3);
  segments.count[kSumDepth] = depth_on ? ReduceBlocks(plane) : 0;
  segments.count[kSumDepthCount] = segments.count[kSumDepth];
  segments.count[kSumSemanticL1] = semantic_on ? ReduceBlocks(colour_count) : 0;
  segments.count[kSumSemanticSsim] = semantic_on ? SsimBlocks(width, height, 3) : 0;
  int block_sum_count = 0;
  for (int s = 0; s < kSumCount; ++s) {
    segments.offset[s] = block_sum_count;
    block_sum_count += segments.count[s];
  }
  block_sums_.Resize(block_sum_count);
  term_sums_.Resize(kSumCount);
  terms_.Resize(1);
  ssim_partials_.Resize(3 * colour_count);
  double* block_sums = block_sums_.data();

  // The weights of TrainingLoss::Evaluate, in the same float arithmetic.
  const float lambda_r = options_.rgb_ssim_lambda;
  LaunchL1(rendered_rgb, target_rgb, colour_count, 1.0f - lambda_r, grad_rgb,
           block_sums + segments.offset[kSumRgbL1]);
  LaunchSsim(width, height, 3, rendered_rgb, target_rgb, -lambda_r, grad_rgb, ssim_partials_.data(),
             block_sums + segments.offset[kSumRgbSsim]);
  if (depth_on) {
    LaunchDepthSums(rendered_depth, target_depth, plane, block_sums + segments.offset[kSumDepth],
                    block_sums + segments.offset[kSumDepthCount]);
  }
  if (semantic_on) {
    const float lambda_s = options_.semantic_ssim_lambda;
    const float weight = options_.semantic_weight;
    LaunchL1(rendered_semantic, target_semantic, colour_count, weight * (1.0f - lambda_s),
             grad_semantic, block_sums + segments.offset[kSumSemanticL1]);
    LaunchSsim(width, height, 3, rendered_semantic, target_semantic, -weight * lambda_s,
               grad_semantic, ssim_partials_.data(),
               block_sums + segments.offset[kSumSemanticSsim]);
  }
  LaunchSumSegments(block_sums, segments, kSumCount, term_sums_.data());
  CombineTermsKernel<<<1, 1>>>(term_sums_.data(), options_, depth_on, semantic_on,
                               static_cast<double>(colour_count), terms_.data());
  CheckLaunch("CombineTermsKernel");
  if (depth_on && grad_depth != nullptr) {
    LaunchDepthGradient(rendered_depth, target_depth, plane, options_.depth_weight,
                        term_sums_.data() + kSumDepthCount, grad_depth);
  }
}

DeviceLossTerms DeviceTrainingLoss::Terms() const {
  if (terms_.empty()) return {};
  DeviceLossTerms terms;
  terms_.Download(&terms);
  return terms;
}

double DeviceL1(const float* a, const float* b, std::size_t n, float weight, float* grad) {
  RGBDS_CHECK(n > 0, "device L1 loss: no values");
  DeviceArray<double> block_sums(ReduceBlocks(n));
  LaunchL1(a, b, n, weight, grad, block_sums.data());
  return SumToHost(block_sums, static_cast<int>(block_sums.size())) / static_cast<double>(n);
}

DeviceDepthLossResult DeviceDepthL1(const float* rendered, const float* target, std::size_t n,
                                    float weight, float* grad) {
  RGBDS_CHECK(n > 0, "device depth L1 loss: no pixels");
  const int blocks = ReduceBlocks(n);
  DeviceArray<double> block_sums(2 * static_cast<std::size_t>(blocks));  // [2, blocks]
  LaunchDepthSums(rendered, target, n, block_sums.data(), block_sums.data() + blocks);
  SumSegments segments;
  segments.count[0] = blocks;
  segments.offset[1] = blocks;
  segments.count[1] = blocks;
  DeviceArray<double> sums(2);  // [2] sum of |r - t|, valid count
  LaunchSumSegments(block_sums.data(), segments, 2, sums.data());
  if (grad != nullptr) LaunchDepthGradient(rendered, target, n, weight, sums.data() + 1, grad);
  const std::vector<double> host = sums.Download();
  DeviceDepthLossResult result;
  result.valid_count = static_cast<std::size_t>(host[1]);
  if (result.valid_count > 0) result.loss = host[0] / static_cast<double>(result.valid_count);
  return result;
}

double DeviceSsim(int width, int height, int channels, const float* rendered, const float* target,
                  float weight, float* grad) {
  CheckImageSize(width, height, "device SSIM");
  RGBDS_CHECK(channels > 0, "device SSIM: image has {} channels, expected at least 1", channels);
  const std::size_t count = static_cast<std::size_t>(width) * height * channels;
  DeviceArray<double> block_sums(SsimBlocks(width, height, channels));
  DeviceArray<float> partials(grad != nullptr ? 3 * count : 0);  // [3, C, H, W]
  LaunchSsim(width, height, channels, rendered, target, weight, grad, partials.data(),
             block_sums.data());
  return SumToHost(block_sums, static_cast<int>(block_sums.size())) / static_cast<double>(count);
}

}  // namespace rgbds::cuda

// Kernels of optimizer_kernels.h. Every float operation is written as an explicit round-to-nearest
// intrinsic (__fmul_rn, __fmaf_rn, ...) in the order GCC evaluates the CPU code: nvcc would
// otherwise contract a * b + c into fmas of its own choosing (and --use_fast_math would change
// division and sqrt), and the results would drift from the CPU's by an ulp per step.
#include <algorithm>
#include <cstddef>

#include "cuda_runtime.h"
#include "optimizer_kernels.h"
#include "rgbds/core/error.h"

namespace rgbds::cuda {
namespace {

constexpr int kThreads = 256;
// Enough blocks to fill an H100 many times over; larger arrays are covered by the grid stride.
constexpr long long kMaxBlocks = 8192;

unsigned BlocksFor(long long count) {
  return static_cast<unsigned>(std::min(kMaxBlocks, (count + kThreads - 1) / kThreads));
}

// The slots of one step that have work (skipped and empty ones left out): row blockIdx.y of the
// launch updates the row-th of them.
struct AdamSlots {
  float* parameter[kAdamSlotCount];       // [count_s]
  float* first[kAdamSlotCount];           // [count_s]
  float* second[kAdamSlotCount];          // [count_s]
  const float* gradient[kAdamSlotCount];  // [count_s]
  long long count[kAdamSlotCount];        // N * stride_s
  float step_size[kAdamSlotCount];
};

// AdamOptimizer::Step's loop body. GCC (-O3 -march=native) compiles
//   first = beta1 * first + one_minus_beta1 * g         as fma(beta1, first, one_minus_beta1 * g),
//   second = beta2 * second + one_minus_beta2 * g * g   as fma(beta2, second, (omb2 * g) * g),
//   p -= step_size * first / (sqrt(second) * inv + eps) with fma(sqrt(second), inv, eps),
// and these are the operations below.
__global__ void AdamStepKernel(AdamSlots slots, DeviceAdamStep step) {
  const int row = static_cast<int>(blockIdx.y);
  const long long count = slots.count[row];
  float* __restrict__ parameter = slots.parameter[row];
  float* __restrict__ first = slots.first[row];
  float* __restrict__ second = slots.second[row];
  const float* __restrict__ gradient = slots.gradient[row];
  const float step_size = slots.step_size[row];
  const long long stride = static_cast<long long>(gridDim.x) * blockDim.x;
  for (long long i = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x; i < count;
       i += stride) {
    const float g = gradient[i];
    const float m = __fmaf_rn(step.beta1, first[i], __fmul_rn(step.one_minus_beta1, g));
    const float v =
        __fmaf_rn(step.beta2, second[i], __fmul_rn(__fmul_rn(step.one_minus_beta2, g), g));
    first[i] = m;
    second[i] = v;
    const float denominator =
        __fmaf_rn(__fsqrt_rn(v), step.inverse_sqrt_bias_correction2, step.epsilon);
    parameter[i] = __fsub_rn(parameter[i], __fdiv_rn(__fmul_rn(step_size, m), denominator));
  }
}

// GaussianMapper::AccumulateDensifyStatistics's loop body, in the order GCC evaluates its Eigen
// expressions: a 3-term row dot product r . x is r0 x0 + (r1 x1 + r2 x2) (Eigen's redux), which
// GCC contracts to fma(r0, x0, fma(r2, x2, r1 x1)); the norm is fma(gu, gu, gv gv).
__global__ void AccumulateDensifyKernel(DeviceModelView model, DeviceGradientsView gradients,
                                        DensifyView view, long long iteration,
                                        float* __restrict__ gradient_sum,           // [N]
                                        std::uint32_t* __restrict__ visible_count,  // [N]
                                        long long* __restrict__ last_visible) {     // [N]
  const float* r = view.rotation;
  const long long count = model.count;
  const long long stride = static_cast<long long>(gridDim.x) * blockDim.x;
  for (long long i = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x; i < count;
       i += stride) {
    if (gradients.opacity_logit[i] == 0.0f) continue;
    const float px = model.position_x[i];
    const float py = model.position_y[i];
    const float pz = model.position_z[i];
    const float z = __fadd_rn(__fmaf_rn(r[6], px, __fmaf_rn(r[8], pz, __fmul_rn(r[7], py))),
                              view.translation[2]);
    const float gx = gradients.position_x[i];
    const float gy = gradients.position_y[i];
    const float gz = gradients.position_z[i];
    const float cam_x = __fmaf_rn(r[0], gx, __fmaf_rn(r[2], gz, __fmul_rn(r[1], gy)));
    const float cam_y = __fmaf_rn(r[3], gx, __fmaf_rn(r[5], gz, __fmul_rn(r[4], gy)));
    const float gu = __fmul_rn(__fmul_rn(__fmul_rn(cam_x, z), view.inverse_fx), view.half_width);
    const float gv = __fmul_rn(__fmul_rn(__fmul_rn(cam_y, z), view.inverse_fy), view.half_height);
    const float norm = __fsqrt_rn(__fmaf_rn(gu, gu, __fmul_rn(gv, gv)));
    gradient_sum[i] = __fadd_rn(gradient_sum[i], norm);
    ++visible_count[i];
    last_visible[i] = iteration;
  }
}

struct RigidMotion {
  double rotation[9];  // row-major
  double translation[3];
};

// GaussianMapper::UpdateKeyframePose's loop body. In double the summation order shows in the
// float result only where the exact value lies within a few double ulps of a float rounding
// boundary (a chance of about 2^-28 per coordinate), so one order serves all three rows: the
// column order GCC uses for rows 0 and 1 (its row 2 is r20 x + (r21 y + r22 z), Eigen's redux).
__global__ void MoveAnchoredKernel(DeviceParametersView parameters,
                                   const std::uint32_t* __restrict__ anchor_keyframe,  // [N]
                                   std::uint32_t keyframe_id, RigidMotion motion) {
  const double* r = motion.rotation;
  const double* t = motion.translation;
  const long long count = parameters.count;
  const long long stride = static_cast<long long>(gridDim.x) * blockDim.x;
  for (long long i = static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x; i < count;
       i += stride) {
    if (anchor_keyframe[i] != keyframe_id) continue;
    const double px = parameters.position_x[i];
    const double py = parameters.position_y[i];
    const double pz = parameters.position_z[i];
    double moved[3];
    for (int k = 0; k < 3; ++k) {
      moved[k] = __dadd_rn(
          t[k], __fma_rn(r[3 * k + 2], pz, __fma_rn(r[3 * k + 1], py, __dmul_rn(r[3 * k], px))));
    }
    parameters.position_x[i] = __double2float_rn(moved[0]);
    parameters.position_y[i] = __double2float_rn(moved[1]);
    parameters.position_z[i] = __double2float_rn(moved[2]);
  }
}

float* ParameterOf(const DeviceParametersView& parameters, int slot) {
  float* const arrays[kAdamSlotCount] = {
      parameters.position_x,    parameters.position_y, parameters.position_z, parameters.log_radius,
      parameters.opacity_logit, parameters.sh_dc,      parameters.sh_rest,    parameters.semantic};
  return arrays[slot];
}

const float* GradientOf(const DeviceGradientsView& gradients, int slot) {
  const float* const arrays[kAdamSlotCount] = {
      gradients.position_x,    gradients.position_y, gradients.position_z, gradients.log_radius,
      gradients.opacity_logit, gradients.sh_dc,      gradients.sh_rest,    gradients.semantic};
  return arrays[slot];
}

constexpr const char* kSlotNames[kAdamSlotCount] = {"position_x", "position_y",    "position_z",
                                                    "log_radius", "opacity_logit", "sh_dc",
                                                    "sh_rest",    "semantic"};

}  // namespace

void AdamStepOnDevice(const DeviceParametersView& parameters, const DeviceGradientsView& gradients,
                      const DeviceMomentsView& moments, const DeviceAdamStep& step) {
  RGBDS_CHECK(parameters.count >= 0, "device Adam: {} Gaussians, expected a count >= 0",
              parameters.count);
  RGBDS_CHECK(parameters.sh_degree >= 0 && parameters.sh_degree <= 3,
              "device Adam: SH degree {}, expected 0 to 3", parameters.sh_degree);
  AdamSlots slots{};
  int rows = 0;
  long long largest = 0;
  for (int s = 0; s < kAdamSlotCount; ++s) {
    const long long count = static_cast<long long>(parameters.count) *
                            static_cast<long long>(AdamSlotStride(s, parameters.sh_degree));
    if (step.skip[s] || count == 0) continue;
    float* parameter = ParameterOf(parameters, s);
    const float* gradient = GradientOf(gradients, s);
    RGBDS_CHECK(parameter != nullptr && gradient != nullptr && moments.first[s] != nullptr &&
                    moments.second[s] != nullptr,
                "device Adam: slot {} ({} values) is not skipped but its parameter, gradient or "
                "moment pointer is null",
                kSlotNames[s], count);
    slots.parameter[rows] = parameter;
    slots.first[rows] = moments.first[s];
    slots.second[rows] = moments.second[s];
    slots.gradient[rows] = gradient;
    slots.count[rows] = count;
    slots.step_size[rows] = step.step_size[s];
    largest = std::max(largest, count);
    ++rows;
  }
  if (rows == 0) return;
  const dim3 grid(BlocksFor(largest), static_cast<unsigned>(rows));
  AdamStepKernel<<<grid, kThreads>>>(slots, step);
  CheckLaunch("AdamStepKernel");
}

void AccumulateDensifyStatisticsOnDevice(const DeviceModelView& model,
                                         const DeviceGradientsView& gradients,
                                         const DensifyView& view, long long iteration,
                                         float* gradient_sum, std::uint32_t* visible_count,
                                         long long* last_visible) {
  RGBDS_CHECK(model.count >= 0, "densify statistics: {} Gaussians, expected a count >= 0",
              model.count);
  if (model.count == 0) return;
  RGBDS_CHECK(model.position_x != nullptr && model.position_y != nullptr &&
                  model.position_z != nullptr && gradients.position_x != nullptr &&
                  gradients.position_y != nullptr && gradients.position_z != nullptr &&
                  gradients.opacity_logit != nullptr,
              "densify statistics: a position or the opacity gradient of {} Gaussians is null",
              model.count);
  RGBDS_CHECK(gradient_sum != nullptr && visible_count != nullptr && last_visible != nullptr,
              "densify statistics: a statistics array of {} Gaussians is null", model.count);
  AccumulateDensifyKernel<<<BlocksFor(model.count), kThreads>>>(
      model, gradients, view, iteration, gradient_sum, visible_count, last_visible);
  CheckLaunch("AccumulateDensifyKernel");
}

void MoveAnchoredGaussiansOnDevice(const DeviceParametersView& parameters,
                                   const std::uint32_t* anchor_keyframe, std::uint32_t keyframe_id,
                                   const double rotation[9], const double translation[3]) {
  RGBDS_CHECK(parameters.count >= 0, "anchored move: {} Gaussians, expected a count >= 0",
              parameters.count);
  if (parameters.count == 0) return;
  RGBDS_CHECK(parameters.position_x != nullptr && parameters.position_y != nullptr &&
                  parameters.position_z != nullptr && anchor_keyframe != nullptr,
              "anchored move: a position or the anchor array of {} Gaussians is null",
              parameters.count);
  RigidMotion motion;
  std::copy(rotation, rotation + 9, motion.rotation);
  std::copy(translation, translation + 3, motion.translation);
  MoveAnchoredKernel<<<BlocksFor(parameters.count), kThreads>>>(parameters, anchor_keyframe,
                                                                keyframe_id, motion);
  CheckLaunch("MoveAnchoredKernel");
}

}  // namespace rgbds::cuda

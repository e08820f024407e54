#pragma once

// The per-iteration parameter updates of the mapper on the device: the Adam step
// (rgbds::AdamOptimizer::Step), the densification statistics
// (GaussianMapper::AccumulateDensifyStatistics) and the rigid move of a keyframe's Gaussians
// (GaussianMapper::UpdateKeyframePose). Each repeats the CPU code's floating-point operations one
// for one (the same roundings, the same fused multiply-adds as GCC emits for the CPU code with
// -march=native), so that the device-resident trainer follows the CPU trainer's trajectory. (A
// CPU build without FMA rounds where these fuse and differs from them by an ulp here and there.)
//
// Plain C++ (no CUDA header). Every pointer is device memory; every function only enqueues work
// on the default stream and returns (the views' contents are copied into the launch, so the
// caller may reuse its structs at once). A view with count 0 is a no-op and may hold null
// pointers. The host-side builders of DeviceAdamStep and DensifyView from the CPU types are in
// adam_step.h (host only, it pulls Eigen).

#include <cstddef>
#include <cstdint>

#include "device_model.h"

namespace rgbds::cuda {

// The arrays AdamOptimizer updates, in its slot order: x, y, z, log_radius, opacity_logit,
// sh_dc, sh_rest, semantic.
inline constexpr int kAdamSlotCount = 8;

// Floats per Gaussian of Adam slot `slot` (0 to 7) for a model of SH degree `sh_degree`.
inline std::size_t AdamSlotStride(int slot, int sh_degree) {
  if (slot == 6) return 3 * static_cast<std::size_t>((sh_degree + 1) * (sh_degree + 1) - 1);
  return slot == 5 || slot == 7 ? 3 : 1;
}

// DeviceModelView's layout with writable pointers: what the optimiser and the pose correction
// modify in place.
struct DeviceParametersView {
  float* position_x = nullptr;     // [N]
  float* position_y = nullptr;     // [N]
  float* position_z = nullptr;     // [N]
  float* log_radius = nullptr;     // [N]
  float* opacity_logit = nullptr;  // [N]
  float* sh_dc = nullptr;          // [N, 3]
  float* sh_rest = nullptr;        // [N, 3, K - 1] (null for degree 0)
  float* semantic = nullptr;       // [N, 3]
  int count = 0;                   // N
  int sh_degree = 0;               // K = (sh_degree + 1)^2
};

// The same buffers for the kernels that only read them (the rasterizer, the statistics).
inline DeviceModelView ReadOnlyView(const DeviceParametersView& parameters) {
  DeviceModelView view;
  view.position_x = parameters.position_x;
  view.position_y = parameters.position_y;
  view.position_z = parameters.position_z;
  view.log_radius = parameters.log_radius;
  view.opacity_logit = parameters.opacity_logit;
  view.sh_dc = parameters.sh_dc;
  view.sh_rest = parameters.sh_rest;
  view.semantic = parameters.semantic;
  view.count = parameters.count;
  view.sh_degree = parameters.sh_degree;
  return view;
}

// Adam's moments, one pair per slot (AdamOptimizer's slot order), each [N, AdamSlotStride(s)]
// like the parameter it belongs to; the caller zeroes them where the CPU starts from zero (a new
// optimiser, appended rows, ZeroMoments).
struct DeviceMomentsView {
  float* first[kAdamSlotCount] = {};   // [N, stride_s] each
  float* second[kAdamSlotCount] = {};  // [N, stride_s] each
};

// One Adam step t (t = 1 for the first): the float scalars of the CPU's update loop. They are
// derived on the host, in double, by the CPU's own code (MakeDeviceAdamStep in adam_step.h), so
// that the device does no double arithmetic the CPU does differently (pow, the rate schedule).
struct DeviceAdamStep {
  // The group rate at this step over (1 - beta1^t), rounded to float, per slot.
  float step_size[kAdamSlotCount] = {};
  // True where the CPU's gradient array is empty: that slot's parameters and moments stay.
  bool skip[kAdamSlotCount] = {};
  float beta1 = 0.0f;
  float beta2 = 0.0f;
  float one_minus_beta1 = 0.0f;  // 1 - beta1 in double, then rounded (not 1 - float(beta1))
  float one_minus_beta2 = 0.0f;
  float inverse_sqrt_bias_correction2 = 0.0f;  // 1 / sqrt(1 - beta2^t)
  float epsilon = 0.0f;
};

// Per value of every slot that is not skipped, with the CPU's roundings:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,
//   p -= step_size m / (sqrt(v) / sqrt(1 - b2^t) + eps).
// `gradients` has the model's layout. A slot that is not skipped and holds values needs its
// parameter, gradient and both moment pointers (throws rgbds::Error otherwise).
void AdamStepOnDevice(const DeviceParametersView& parameters, const DeviceGradientsView& gradients,
                      const DeviceMomentsView& moments, const DeviceAdamStep& step);

// The view of one training iteration in float, as AccumulateDensifyStatistics converts it.
struct DensifyView {
  float rotation[9] = {};     // R_cam_world, row-major [3, 3]
  float translation[3] = {};  // t_cam_world [3]
  float half_width = 0.0f;    // image width / 2, pixels
  float half_height = 0.0f;   // image height / 2, pixels
  float inverse_fx = 0.0f;    // 1 / fx
  float inverse_fy = 0.0f;    // 1 / fy
};

// For every Gaussian with a non-zero opacity gradient (it composited somewhere in the view):
// adds its view-space gradient norm |(dL/du W/2, dL/dv H/2)| (the world gradient of its mean
// rotated into the camera, times z / f) to gradient_sum, increments visible_count and sets
// last_visible to `iteration`. Other rows are not touched. Needs the model's positions and the
// gradients' positions and opacity_logit.
void AccumulateDensifyStatisticsOnDevice(const DeviceModelView& model,
                                         const DeviceGradientsView& gradients,
                                         const DensifyView& view, long long iteration,
                                         float* gradient_sum,           // [N]
                                         std::uint32_t* visible_count,  // [N]
                                         long long* last_visible);      // [N]

// The rigid correction of one keyframe's Gaussians: p = R p + t, in double, rounded to float, for
// every Gaussian whose anchor_keyframe is `keyframe_id` (the others are not touched). `rotation`
// (row-major [3, 3]) and `translation` [3] are host arrays, copied into the launch.
void MoveAnchoredGaussiansOnDevice(const DeviceParametersView& parameters,
                                   const std::uint32_t* anchor_keyframe,  // [N]
                                   std::uint32_t keyframe_id, const double rotation[9],
                                   const double translation[3]);

}  // namespace rgbds::cuda

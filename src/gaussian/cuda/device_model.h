#pragma once

// Views of Gaussian parameters and their gradients in device memory, laid out exactly like
// GaussianModel / GaussianGradients (structure of arrays, same strides). Plain pointers: the
// kernels of every part of the CUDA back-end (rasterizer, losses, optimiser) take these views;
// the owners (DeviceArray members of the host-side classes) stay outside the kernels.

#include <cstddef>
#include <cstdint>

namespace rgbds::cuda {

struct DeviceModelView {
  const float* position_x = nullptr;     // [N]
  const float* position_y = nullptr;     // [N]
  const float* position_z = nullptr;     // [N]
  const float* log_radius = nullptr;     // [N]
  const float* opacity_logit = nullptr;  // [N]
  const float* sh_dc = nullptr;          // [N, 3]
  const float* sh_rest = nullptr;        // [N, 3, K - 1] (null for degree 0)
  const float* semantic = nullptr;       // [N, 3]
  int count = 0;                         // N
  int sh_degree = 0;                     // K = (sh_degree + 1)^2
};

struct DeviceGradientsView {
  float* position_x = nullptr;     // [N]
  float* position_y = nullptr;     // [N]
  float* position_z = nullptr;     // [N]
  float* log_radius = nullptr;     // [N]
  float* opacity_logit = nullptr;  // [N]
  float* sh_dc = nullptr;          // [N, 3]
  float* sh_rest = nullptr;        // [N, 3, K - 1] (null for degree 0)
  float* semantic = nullptr;       // [N, 3]
};

}  // namespace rgbds::cuda

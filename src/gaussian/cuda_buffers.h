#pragma once

// Host-side owners of the CUDA back-end's device memory, shared by the Rasterizer-interface
// wrapper (cuda_rasterizer.cc) and the device-resident trainer (cuda_trainer.cc): the model's
// arrays, its gradients, the rendered images, and the conversion of a RenderView.

#include <cstdint>

#include "cuda/device_array.h"
#include "cuda/device_model.h"
#include "cuda/raster_kernels.h"
#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// The view as the kernels take it (double, like the CPU back-end's ViewParameters).
cuda::RasterView MakeRasterView(const RenderView& view, const RasterizerOptions& options);

// A GaussianModel's arrays in device memory.
class CudaModelBuffers {
 public:
  void Upload(const GaussianModel& model);
  // Into a host model of the same size and SH degree (its arrays are overwritten).
  void Download(GaussianModel* model) const;
  int count() const { return count_; }
  int sh_degree() const { return sh_degree_; }
  cuda::DeviceModelView view() const;

  cuda::DeviceArray<float> position_x, position_y, position_z;  // [N]
  cuda::DeviceArray<float> log_radius, opacity_logit;           // [N]
  cuda::DeviceArray<float> sh_dc;                               // [N, 3]
  cuda::DeviceArray<float> sh_rest;                             // [N, 3, K - 1]
  cuda::DeviceArray<float> semantic;                            // [N, 3]
  cuda::DeviceArray<std::uint32_t> anchor_keyframe;             // [N]

 private:
  int count_ = 0;
  int sh_degree_ = 0;
};

// dL/d(parameters) in device memory, the model's layout.
class CudaGradientBuffers {
 public:
  void ResizeAndZero(int count, int sh_degree);
  cuda::DeviceGradientsView view();
  // Adds the device gradients into `gradients` (sized for the model by ResetFor()).
  void AddTo(GaussianGradients* gradients) const;

  cuda::DeviceArray<float> position_x, position_y, position_z;  // [N]
  cuda::DeviceArray<float> log_radius, opacity_logit;           // [N]
  cuda::DeviceArray<float> sh_dc;                               // [N, 3]
  cuda::DeviceArray<float> sh_rest;                             // [N, 3, K - 1]
  cuda::DeviceArray<float> semantic;                            // [N, 3]
};

// The rasterizer's outputs in device memory.
class CudaRenderBuffers {
 public:
  void Resize(int width, int height);
  cuda::RenderTargets targets();
  void Download(RenderOutput* output) const;
  int width() const { return width_; }
  int height() const { return height_; }

  cuda::DeviceArray<float> rgb;                   // [3, H, W]
  cuda::DeviceArray<float> depth;                 // [1, H, W]
  cuda::DeviceArray<float> alpha;                 // [1, H, W]
  cuda::DeviceArray<float> semantic;              // [3, H, W]
  cuda::DeviceArray<std::uint32_t> contributors;  // [H, W]

 private:
  int width_ = 0, height_ = 0;
};

}  // namespace rgbds

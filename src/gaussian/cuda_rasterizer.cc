// The CUDA back-end behind the Rasterizer interface: checks shapes, uploads the model and the
// output gradients, runs the kernels of cuda/raster_*.cu, and downloads images and gradients.
// (Training does not come through here: cuda_trainer.cc keeps the model on the device.)
#include <memory>

#include "cuda/cuda_runtime.h"
#include "cuda/raster_kernels.h"
#include "cuda_buffers.h"
#include "rasterizer_checks.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/compute_device.h"

namespace rgbds {
namespace {

class CudaRasterizer final : public Rasterizer {
 public:
  explicit CudaRasterizer(const RasterizerOptions& options) : options_(options) {
    options_.Check();
  }

  void Forward(const GaussianModel& model, const RenderView& view, RenderOutput* output) override {
    RGBDS_CHECK(output != nullptr, "Rasterizer::Forward: output is null");
    view.camera.Check("rasterizer view");
    CheckModel(model);
    model_.Upload(model);
    const cuda::RasterView raster_view = MakeRasterView(view, options_);
    images_.Resize(raster_view.width, raster_view.height);
    state_.Forward(model_.view(), raster_view, images_.targets());
    images_.Download(output);
    forward_model_ = &model;
    forward_size_ = model.size();
    stats_ = {};
    stats_.gaussians = model.size();
    stats_.visible_gaussians = state_.counts().visible;
    stats_.tile_pairs = state_.counts().pairs;
    stats_.forward_working_bytes = state_.working_bytes();
  }

  void Backward(const GaussianModel& model, const RenderView& view, const RenderOutput& output,
                const RenderOutputGradients& output_gradients,
                GaussianGradients* gradients) override {
    RGBDS_CHECK(gradients != nullptr, "Rasterizer::Backward: gradients is null");
    RGBDS_CHECK(forward_model_ == &model && forward_size_ == model.size() &&
                    state_.width() == view.camera.width() &&
                    state_.height() == view.camera.height(),
                "Rasterizer::Backward must follow Forward() of the same model and view");
    CheckGradients(model, *gradients);
    const int width = state_.width(), height = state_.height();
    CheckGradientImage(output_gradients.rgb, 3, "rgb", width, height);
    CheckGradientImage(output_gradients.depth, 1, "depth", width, height);
    CheckGradientImage(output_gradients.alpha, 1, "alpha", width, height);
    CheckGradientImage(output_gradients.semantic, 3, "semantic", width, height);
    cuda::OutputGradientsView planes;
    planes.rgb = UploadOrNull(output_gradients.rgb, &grad_rgb_);
    planes.depth = UploadOrNull(output_gradients.depth, &grad_depth_);
    planes.alpha = UploadOrNull(output_gradients.alpha, &grad_alpha_);
    planes.semantic = UploadOrNull(output_gradients.semantic, &grad_semantic_);
    gradient_buffers_.ResizeAndZero(model_.count(), model_.sh_degree());
    state_.Backward(model_.view(), MakeRasterView(view, options_), planes,
                    gradient_buffers_.view());
    gradient_buffers_.AddTo(gradients);
    gradients->all_rows = true;  // the kernels run over the whole model
    stats_.backward_working_bytes = state_.working_bytes();
  }

  RasterizerStats stats() const override { return stats_; }

 private:
  static const float* UploadOrNull(const FloatImage& image, cuda::DeviceArray<float>* device) {
    if (image.empty()) return nullptr;
    device->Upload(image.data);
    return device->data();
  }

  RasterizerOptions options_;
  CudaModelBuffers model_;
  CudaRenderBuffers images_;
  CudaGradientBuffers gradient_buffers_;
  cuda::DeviceArray<float> grad_rgb_, grad_depth_, grad_alpha_, grad_semantic_;
  cuda::RasterizerState state_;
  const GaussianModel* forward_model_ = nullptr;
  std::size_t forward_size_ = 0;
  RasterizerStats stats_;
};

}  // namespace

std::unique_ptr<Rasterizer> MakeCudaRasterizer(const RasterizerOptions& options) {
  ResolveComputeDevice(ComputeDevice::kCuda);  // throws with the reason where it cannot run
  return std::make_unique<CudaRasterizer>(options);
}

}  // namespace rgbds

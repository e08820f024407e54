#include "cuda_buffers.h"

#include <vector>

#include "rgbds/core/error.h"
#include "view_geometry.h"

namespace rgbds {
namespace {

void AddDownloaded(const cuda::DeviceArray<float>& device, std::vector<float>* host,
                   std::vector<float>* scratch) {
  RGBDS_CHECK(device.size() == host->size(),
              "CUDA gradients hold {} values, the host array {} (call ResetFor for this model)",
              device.size(), host->size());
  device.Download(scratch);
  for (std::size_t k = 0; k < host->size(); ++k) (*host)[k] += (*scratch)[k];
}

}  // namespace

cuda::RasterView MakeRasterView(const RenderView& view, const RasterizerOptions& options) {
  cuda::RasterView v{};
  v.geometry = raster::MakeViewGeometry(view, options);
  v.width = view.camera.width();
  v.height = view.camera.height();
  for (int c = 0; c < 3; ++c) v.background[c] = options.background[c];
  return v;
}

void CudaModelBuffers::Upload(const GaussianModel& model) {
  count_ = static_cast<int>(model.size());
  sh_degree_ = model.sh_degree();
  position_x.Upload(model.position_x);
  position_y.Upload(model.position_y);
  position_z.Upload(model.position_z);
  log_radius.Upload(model.log_radius);
  opacity_logit.Upload(model.opacity_logit);
  sh_dc.Upload(model.sh_dc);
  sh_rest.Upload(model.sh_rest);
  semantic.Upload(model.semantic);
  anchor_keyframe.Upload(model.anchor_keyframe);
}

void CudaModelBuffers::Download(GaussianModel* model) const {
  RGBDS_CHECK(model->size() == static_cast<std::size_t>(count_) && model->sh_degree() == sh_degree_,
              "CUDA model of {} Gaussians (SH degree {}) cannot be copied into a host model of {} "
              "(degree {})",
              count_, sh_degree_, model->size(), model->sh_degree());
  position_x.Download(&model->position_x);
  position_y.Download(&model->position_y);
  position_z.Download(&model->position_z);
  log_radius.Download(&model->log_radius);
  opacity_logit.Download(&model->opacity_logit);
  sh_dc.Download(&model->sh_dc);
  sh_rest.Download(&model->sh_rest);
  semantic.Download(&model->semantic);
  anchor_keyframe.Download(&model->anchor_keyframe);
}

cuda::DeviceModelView CudaModelBuffers::view() const {
  cuda::DeviceModelView v;
  v.position_x = position_x.data();
  v.position_y = position_y.data();
  v.position_z = position_z.data();
  v.log_radius = log_radius.data();
  v.opacity_logit = opacity_logit.data();
  v.sh_dc = sh_dc.data();
  v.sh_rest = sh_rest.data();
  v.semantic = semantic.data();
  v.count = count_;
  v.sh_degree = sh_degree_;
  return v;
}

void CudaGradientBuffers::ResizeAndZero(int count, int sh_degree) {
  const std::size_t n = static_cast<std::size_t>(count);
  const std::size_t rest = static_cast<std::size_t>((sh_degree + 1) * (sh_degree + 1) - 1);
  for (auto* array : {&position_x, &position_y, &position_z, &log_radius, &opacity_logit}) {
    array->Resize(n);
    array->Zero();
  }
  sh_dc.Resize(3 * n);
  sh_dc.Zero();
  sh_rest.Resize(3 * rest * n);
  sh_rest.Zero();
  semantic.Resize(3 * n);
  semantic.Zero();
}

cuda::DeviceGradientsView CudaGradientBuffers::view() {
  cuda::DeviceGradientsView v;
  v.position_x = position_x.data();
  v.position_y = position_y.data();
  v.position_z = position_z.data();
  v.log_radius = log_radius.data();
  v.opacity_logit = opacity_logit.data();
  v.sh_dc = sh_dc.data();
  v.sh_rest = sh_rest.data();
  v.semantic = semantic.data();
  return v;
}

void CudaGradientBuffers::AddTo(GaussianGradients* gradients) const {
  std::vector<float> scratch;
  AddDownloaded(position_x, &gradients->position_x, &scratch);
  AddDownloaded(position_y, &gradients->position_y, &scratch);
  AddDownloaded(position_z, &gradients->position_z, &scratch);
  AddDownloaded(log_radius, &gradients->log_radius, &scratch);
  AddDownloaded(opacity_logit, &gradients->opacity_logit, &scratch);
  AddDownloaded(sh_dc, &gradients->sh_dc, &scratch);
  AddDownloaded(sh_rest, &gradients->sh_rest, &scratch);
  AddDownloaded(semantic, &gradients->semantic, &scratch);
}

void CudaRenderBuffers::Resize(int width, int height) {
  width_ = width;
  height_ = height;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  rgb.Resize(3 * pixels);
  depth.Resize(pixels);
  alpha.Resize(pixels);
  semantic.Resize(3 * pixels);
  contributors.Resize(pixels);
}

cuda::RenderTargets CudaRenderBuffers::targets() {
  cuda::RenderTargets t;
  t.rgb = rgb.data();
  t.depth = depth.data();
  t.alpha = alpha.data();
  t.semantic = semantic.data();
  t.contributors = contributors.data();
  return t;
}

void CudaRenderBuffers::Download(RenderOutput* output) const {
  output->rgb.Resize(width_, height_, 3);
  output->depth.Resize(width_, height_, 1);
  output->alpha.Resize(width_, height_, 1);
  output->semantic.Resize(width_, height_, 3);
  rgb.Download(output->rgb.data.data());
  depth.Download(output->depth.data.data());
  alpha.Download(output->alpha.data.data());
  semantic.Download(output->semantic.data.data());
  contributors.Download(&output->contributors);
}

}  // namespace rgbds

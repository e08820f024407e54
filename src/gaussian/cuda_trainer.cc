// The device-resident training loop of the CUDA back-end (resident_trainer.h): the model, its
// gradients, Adam's moments, the densification statistics and the keyframe images it has trained
// on (until the mapper releases them) live in device memory; one iteration launches the
// rasterizer, loss, statistics and Adam kernels and reads back only the loss terms and the
// rasterizer's pair count.
#include <array>
#include <map>
#include <memory>
#include <utility>

#include "cuda/adam_step.h"
#include "cuda/cuda_runtime.h"
#include "cuda/device_array.h"
#include "cuda/loss_kernels.h"
#include "cuda/optimizer_kernels.h"
#include "cuda/raster_kernels.h"
#include "cuda_buffers.h"
#include "resident_trainer.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/compute_device.h"

namespace rgbds {
namespace {

// AdamOptimizer's slots as (group, array) pairs, in its order (the device moments' order).
constexpr std::pair<AdamGroup, int> kSlots[cuda::kAdamSlotCount] = {
    {AdamGroup::kPosition, 0},  {AdamGroup::kPosition, 1}, {AdamGroup::kPosition, 2},
    {AdamGroup::kLogRadius, 0}, {AdamGroup::kOpacity, 0},  {AdamGroup::kShDc, 0},
    {AdamGroup::kShRest, 0},    {AdamGroup::kSemantic, 0}};

// One pyramid level of a keyframe in device memory.
struct DeviceTargets {
  int width = 0, height = 0;
  cuda::DeviceArray<float> rgb;       // [3, H, W]
  cuda::DeviceArray<float> depth;     // [H, W] (empty: no depth)
  cuda::DeviceArray<float> semantic;  // [3, H, W] (empty: no semantic)
};

cuda::DeviceLossOptions DeviceLoss(const TrainingLossOptions& loss) {
  cuda::DeviceLossOptions options;
  options.rgb_ssim_lambda = loss.rgb_ssim_lambda;
  options.semantic_ssim_lambda = loss.semantic_ssim_lambda;
  options.use_depth = loss.use_depth;
  options.use_semantic = loss.use_semantic;
  options.depth_weight = loss.depth_weight;
  options.semantic_weight = loss.semantic_weight;
  return options;
}

TrainingLossTerms HostTerms(const cuda::DeviceLossTerms& device) {
  TrainingLossTerms terms;
  terms.rgb_l1 = device.rgb_l1;
  terms.rgb_ssim = device.rgb_ssim;
  terms.rgb = device.rgb;
  terms.depth = device.depth;
  terms.depth_valid_count = device.depth_valid_count;
  terms.semantic_l1 = device.semantic_l1;
  terms.semantic_ssim = device.semantic_ssim;
  terms.semantic = device.semantic;
  terms.total = device.total;
  return terms;
}

class CudaTrainer final : public ResidentTrainer {
 public:
  explicit CudaTrainer(const GaussianMapperOptions& options)
      : options_(options), loss_(DeviceLoss(options.loss)) {}

  void Upload(const GaussianModel& model, const AdamOptimizer& optimizer,
              const DensifyStatistics& statistics) override {
    model_.Upload(model);
    step_ = optimizer.step();
    for (int s = 0; s < cuda::kAdamSlotCount; ++s) {
      first_[s].Upload(optimizer.first_moment(kSlots[s].first, kSlots[s].second));
      second_[s].Upload(optimizer.second_moment(kSlots[s].first, kSlots[s].second));
    }
    gradient_sum_.Upload(*statistics.gradient_sum);
    visible_count_.Upload(*statistics.visible_count);
    last_visible_.Upload(*statistics.last_visible);
  }

  void Download(GaussianModel* model, AdamOptimizer* optimizer,
                const DensifyStatistics& statistics) override {
    model_.Download(model);
    std::array<std::vector<float>, 8> first, second;
    for (int s = 0; s < cuda::kAdamSlotCount; ++s) {
      first_[s].Download(&first[s]);
      second_[s].Download(&second[s]);
    }
    optimizer->Restore(step_, first, second);
    gradient_sum_.Download(statistics.gradient_sum);
    visible_count_.Download(statistics.visible_count);
    last_visible_.Download(statistics.last_visible);
  }

  TrainingLossTerms Iterate(std::uint32_t keyframe_id, int level, const ImagePyramidLevel& images,
                            const RenderView& view, long long iteration) override {
    const DeviceTargets& targets = TargetsOf(keyframe_id, level, images);
    const int width = targets.width, height = targets.height;
    RGBDS_CHECK(view.camera.width() == width && view.camera.height() == height,
                "CUDA trainer: view of {}x{} for keyframe {} level {} of {}x{}",
                view.camera.width(), view.camera.height(), keyframe_id, level, width, height);
    const cuda::RasterView raster_view = MakeRasterView(view, options_.rasterizer);
    render_.Resize(width, height);
    rasterizer_.Forward(model_.view(), raster_view, render_.targets());

    const std::size_t pixels = static_cast<std::size_t>(width) * height;
    grad_rgb_.Resize(3 * pixels);
    grad_depth_.Resize(pixels);
    grad_semantic_.Resize(3 * pixels);
    loss_.Evaluate(width, height, render_.rgb.data(), render_.depth.data(), render_.semantic.data(),
                   targets.rgb.data(), targets.depth.empty() ? nullptr : targets.depth.data(),
                   targets.semantic.empty() ? nullptr : targets.semantic.data(), grad_rgb_.data(),
                   grad_depth_.data(), grad_semantic_.data());
    cuda::OutputGradientsView output_gradients;
    output_gradients.rgb = grad_rgb_.data();
    output_gradients.depth = loss_.depth_on() ? grad_depth_.data() : nullptr;
    output_gradients.semantic = loss_.semantic_on() ? grad_semantic_.data() : nullptr;
    gradients_.ResizeAndZero(model_.count(), model_.sh_degree());
    rasterizer_.Backward(model_.view(), raster_view, output_gradients, gradients_.view());

    cuda::AccumulateDensifyStatisticsOnDevice(
        model_.view(), gradients_.view(), cuda::MakeDensifyView(view), iteration,
        gradient_sum_.data(), visible_count_.data(), last_visible_.data());
    ++step_;
    bool skip[cuda::kAdamSlotCount] = {};
    // The CPU optimiser skips an empty gradient array: sh_rest at degree 0.
    skip[6] = model_.sh_degree() == 0;
    cuda::AdamStepOnDevice(Parameters(), gradients_.view(), Moments(),
                           cuda::MakeDeviceAdamStep(options_.adam, step_, skip));
    return HostTerms(loss_.Terms());
  }

  void ReleaseKeyframeImages(std::uint32_t keyframe_id) override {
    // Ordered by (keyframe id, level): the keyframe's levels are adjacent.
    auto entry = targets_.lower_bound({keyframe_id, 0});
    while (entry != targets_.end() && entry->first.first == keyframe_id) {
      entry = targets_.erase(entry);
    }
  }

  void Render(const RenderView& view, RenderOutput* output) override {
    const cuda::RasterView raster_view = MakeRasterView(view, options_.rasterizer);
    render_.Resize(raster_view.width, raster_view.height);
    rasterizer_.Forward(model_.view(), raster_view, render_.targets());
    render_.Download(output);
  }

  void MoveAnchored(std::uint32_t keyframe_id, const Pose& correction) override {
    const Eigen::Matrix3d rotation = correction.linear();
    const Eigen::Vector3d translation = correction.translation();
    double r[9], t[3];
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) r[3 * row + col] = rotation(row, col);
      t[row] = translation[row];
    }
    cuda::MoveAnchoredGaussiansOnDevice(Parameters(), model_.anchor_keyframe.data(), keyframe_id, r,
                                        t);
  }

  std::size_t device_bytes() const override {
    std::size_t bytes = rasterizer_.working_bytes();
    for (const auto& entry : targets_) {
      bytes += entry.second.rgb.capacity() * sizeof(float) +
               entry.second.depth.capacity() * sizeof(float) +
               entry.second.semantic.capacity() * sizeof(float);
    }
    const std::size_t per_gaussian_floats = model_.position_x.capacity() * 5 +
                                            model_.sh_dc.capacity() + model_.sh_rest.capacity() +
                                            model_.semantic.capacity();
    // Parameters, gradients, two moments; anchors, statistics.
    bytes += 4 * per_gaussian_floats * sizeof(float) +
             model_.anchor_keyframe.capacity() * sizeof(std::uint32_t) +
             gradient_sum_.capacity() * sizeof(float) +
             visible_count_.capacity() * sizeof(std::uint32_t) +
             last_visible_.capacity() * sizeof(long long);
    return bytes;
  }

 private:
  const DeviceTargets& TargetsOf(std::uint32_t keyframe_id, int level,
                                 const ImagePyramidLevel& images) {
    DeviceTargets& targets = targets_[{keyframe_id, level}];
    if (targets.width == 0) {
      targets.width = images.rgb.width;
      targets.height = images.rgb.height;
      targets.rgb.Upload(images.rgb.data);
      if (!images.depth.empty()) targets.depth.Upload(images.depth.data);
      if (!images.semantic.empty()) targets.semantic.Upload(images.semantic.data);
    }
    return targets;
  }

  cuda::DeviceParametersView Parameters() {
    cuda::DeviceParametersView p;
    p.position_x = model_.position_x.data();
    p.position_y = model_.position_y.data();
    p.position_z = model_.position_z.data();
    p.log_radius = model_.log_radius.data();
    p.opacity_logit = model_.opacity_logit.data();
    p.sh_dc = model_.sh_dc.data();
    p.sh_rest = model_.sh_rest.data();
    p.semantic = model_.semantic.data();
    p.count = model_.count();
    p.sh_degree = model_.sh_degree();
    return p;
  }

  cuda::DeviceMomentsView Moments() {
    cuda::DeviceMomentsView m;
    for (int s = 0; s < cuda::kAdamSlotCount; ++s) {
      m.first[s] = first_[s].data();
      m.second[s] = second_[s].data();
    }
    return m;
  }

  GaussianMapperOptions options_;
  CudaModelBuffers model_;
  CudaGradientBuffers gradients_;
  CudaRenderBuffers render_;
  cuda::RasterizerState rasterizer_;
  cuda::DeviceTrainingLoss loss_;
  cuda::DeviceArray<float> grad_rgb_, grad_depth_, grad_semantic_;  // [3|1, H, W]
  std::array<cuda::DeviceArray<float>, cuda::kAdamSlotCount> first_, second_;
  cuda::DeviceArray<float> gradient_sum_;           // [N]
  cuda::DeviceArray<std::uint32_t> visible_count_;  // [N]
  cuda::DeviceArray<long long> last_visible_;       // [N]
  long long step_ = 0;
  // Keyframe images by (keyframe id, pyramid level), uploaded on first use (again after
  // ReleaseKeyframeImages).
  std::map<std::pair<std::uint32_t, int>, DeviceTargets> targets_;
};

}  // namespace

std::unique_ptr<ResidentTrainer> MakeCudaTrainer(const GaussianMapperOptions& options) {
  ResolveComputeDevice(ComputeDevice::kCuda);  // throws with the reason where it cannot run
  return std::make_unique<CudaTrainer>(options);
}

}  // namespace rgbds

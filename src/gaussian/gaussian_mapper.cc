#include "rgbds/gaussian/gaussian_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <numeric>
#include <sstream>
#include <utility>

#include <omp.h>

#include "gaussian_mapper_internal.h"
#include "resident_trainer.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"
#include "rgbds/gaussian/gaussian_ply.h"

namespace rgbds {

using mapper_internal::CheckKeyframePose;
using mapper_internal::Logit;
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool IsFinitePose(const Pose& pose) { return pose.matrix().allFinite(); }

std::size_t PyramidBytes(const ImagePyramid& pyramid) {
  std::size_t bytes = 0;
  for (int l = 0; l < pyramid.levels(); ++l) {
    const ImagePyramidLevel& level = pyramid.level(l);
    bytes += sizeof(float) * (level.rgb.data.size() + level.depth.data.size() +
                              level.semantic.data.size() + level.mask.data.size()) +
             level.semantic_ids.total() * level.semantic_ids.elemSize();
  }
  return bytes;
}

}  // namespace

void TrainingSchedule::Check() const {
  RGBDS_CHECK(recent_window >= 1, "training schedule: recent_window is {}, expected at least 1",
              recent_window);
  RGBDS_CHECK(recent_probability >= 0.0 && recent_probability <= 1.0,
              "training schedule: recent_probability is {}, expected a probability in [0, 1]",
              recent_probability);
  RGBDS_CHECK(coarse_uses_per_level >= 0,
              "training schedule: coarse_uses_per_level is {}, expected a non-negative count",
              coarse_uses_per_level);
}

void SeedingOptions::Check() const {
  RGBDS_CHECK(stride >= 1, "seeding: stride is {}, expected at least 1 pixel", stride);
  RGBDS_CHECK(alpha_threshold >= 0.0f && alpha_threshold <= 1.0f,
              "seeding: alpha_threshold is {}, expected [0, 1]", alpha_threshold);
  RGBDS_CHECK(depth_error_ratio > 0.0f, "seeding: depth_error_ratio is {}, expected > 0",
              depth_error_ratio);
  RGBDS_CHECK(radius_scale > 0.0f, "seeding: radius_scale is {}, expected > 0", radius_scale);
  RGBDS_CHECK(initial_opacity > 0.0f && initial_opacity < 1.0f,
              "seeding: initial_opacity is {}, expected (0, 1)", initial_opacity);
  RGBDS_CHECK(detail_stride == 0 || (detail_stride >= 1 && detail_stride < stride),
              "seeding: detail_stride is {}, expected 0 (off) or 1 to stride - 1 = {}",
              detail_stride, stride - 1);
  RGBDS_CHECK(detail_contrast >= 0.0f && detail_contrast <= 1.0f,
              "seeding: detail_contrast is {}, expected [0, 1]", detail_contrast);
  RGBDS_CHECK(flat_contrast >= 0.0f && flat_contrast <= 1.0f,
              "seeding: flat_contrast is {}, expected [0, 1] (0 = off)", flat_contrast);
  RGBDS_CHECK(colour_error >= 0.0f && colour_error <= 1.0f,
              "seeding: colour_error is {}, expected [0, 1] (0 = off)", colour_error);
}

void DensifyOptions::Check() const {
  RGBDS_CHECK(interval >= 0, "densify: interval is {}, expected >= 0", interval);
  RGBDS_CHECK(gradient_threshold > 0.0f, "densify: gradient_threshold is {}, expected > 0",
              gradient_threshold);
  RGBDS_CHECK(split_radius > 0.0f, "densify: split_radius is {}, expected > 0", split_radius);
  RGBDS_CHECK(split_children >= 2 && split_children <= 8,
              "densify: split_children is {}, expected 2 to 8", split_children);
  RGBDS_CHECK(split_shrink > 1.0f, "densify: split_shrink is {}, expected > 1", split_shrink);
  RGBDS_CHECK(prune_opacity >= 0.0f && prune_opacity < 1.0f,
              "densify: prune_opacity is {}, expected [0, 1)", prune_opacity);
  RGBDS_CHECK(max_radius > 0.0f, "densify: max_radius is {}, expected > 0", max_radius);
  RGBDS_CHECK(std::isfinite(prune_contribution) && prune_contribution >= 0.0f,
              "densify: prune_contribution is {}, expected >= 0 (0 = off)", prune_contribution);
  RGBDS_CHECK(contribution_views >= 1, "densify: contribution_views is {}, expected >= 1",
              contribution_views);
  RGBDS_CHECK(visibility_window >= 1, "densify: visibility_window is {}, expected >= 1",
              visibility_window);
  RGBDS_CHECK(max_gaussians >= 1, "densify: max_gaussians is {}, expected >= 1", max_gaussians);
}

GaussianMapperOptions GaussianMapperOptions::FromSettings(const GaussianOptions& settings) {
  settings.Check();
  GaussianMapperOptions options;
  options.pyramid_levels = settings.pyramid_levels;
  options.sh_degree = settings.sh_degree;
  options.schedule.coarse_uses_per_level = settings.coarse_uses_per_level;
  options.seeding.stride = settings.seed_stride;
  options.seeding.detail_stride = settings.seed_detail_stride;
  options.seeding.detail_contrast = static_cast<float>(settings.seed_detail_contrast);
  options.seeding.flat_contrast = static_cast<float>(settings.seed_flat_contrast);
  options.seeding.colour_error = static_cast<float>(settings.seed_colour_error);
  options.densify.interval = settings.densify_interval;
  options.densify.gradient_threshold = static_cast<float>(settings.densify_gradient);
  options.densify.prune_opacity = static_cast<float>(settings.prune_opacity);
  options.densify.prune_contribution = static_cast<float>(settings.prune_contribution);
  options.densify.max_gaussians = static_cast<std::size_t>(settings.max_gaussians);
  options.keyframe_image_cache_bytes = static_cast<std::size_t>(settings.keyframe_image_cache_mb)
                                       << 20;
  options.loss.rgb_ssim_lambda = static_cast<float>(settings.lambda_rgb);
  options.loss.semantic_ssim_lambda = static_cast<float>(settings.lambda_semantic);
  options.loss.use_depth = settings.use_depth;
  options.loss.use_semantic = settings.use_semantic;
  options.loss.depth_weight = static_cast<float>(settings.depth_weight);
  options.loss.semantic_weight = static_cast<float>(settings.semantic_weight);
  options.exposure.mode = ParseExposureMode(settings.exposure, "key 'Gaussian.exposure'");
  options.adam.position.lr_init = settings.position_lr;
  options.adam.position.lr_final = settings.position_lr_final;
  options.adam.position.max_steps = settings.position_lr_steps;
  options.adam.log_radius_lr = settings.radius_lr;
  options.adam.opacity_lr = settings.opacity_lr;
  options.adam.sh_dc_lr = settings.colour_lr;
  options.adam.sh_rest_lr = settings.sh_rest_lr;
  options.adam.semantic_lr = settings.semantic_lr;
  return options;
}

void GaussianMapperOptions::Check() const {
  RGBDS_CHECK(pyramid_levels >= 1 && pyramid_levels <= 8,
              "mapper: pyramid_levels is {}, expected 1 to 8", pyramid_levels);
  RGBDS_CHECK(sh_degree >= 0 && sh_degree <= 3, "mapper: sh_degree is {}, expected 0 to 3",
              sh_degree);
  RGBDS_CHECK(threads >= 0, "mapper: threads is {}, expected >= 0 (0 = all)", threads);
  RGBDS_CHECK(cull_chunk_rows >= 1, "mapper: cull_chunk_rows is 0, expected at least 1");
  RGBDS_CHECK(keyframe_image_cache_bytes >= 1,
              "mapper: keyframe_image_cache_bytes is {}, expected at least 1 byte",
              keyframe_image_cache_bytes);
  schedule.Check();
  seeding.Check();
  densify.Check();
  loss.Check();
  adam.Check();
  rasterizer.Check();
  exposure.Check();
}

namespace {

GaussianMapperOptions WithThreads(GaussianMapperOptions options) {
  options.Check();
  if (options.threads > 0) {
    if (options.rasterizer.threads == 0) options.rasterizer.threads = options.threads;
    if (options.loss.threads == 0) options.loss.threads = options.threads;
    if (options.adam.threads == 0) options.adam.threads = options.threads;
  }
  return options;
}

}  // namespace

namespace {

std::unique_ptr<Undistorter> UndistorterFor(const PinholeCamera& camera) {
  camera.Check("Gaussian mapper camera");
  if (camera.distortion().IsZero()) return nullptr;
  return std::make_unique<Undistorter>(camera);
}

}  // namespace

GaussianMapper::GaussianMapper(const PinholeCamera& camera, const GaussianMapperOptions& options)
    : undistorter_(UndistorterFor(camera)),
      camera_(undistorter_ != nullptr ? undistorter_->camera() : camera),
      options_(WithThreads(options)),
      // The model's hard limit is twice the budget: a densify pass appends the children before it
      // removes their parents; the mapper itself keeps the size within the budget.
      model_(options_.sh_degree, 2 * options_.densify.max_gaussians),
      optimizer_(options_.adam, model_),
      random_(options_.seed),
      culler_(options_.cull_chunk_rows, options_.threads) {
  const bool cuda = ResolveComputeDevice(options_.device) == ComputeDevice::kCuda;
  if (cuda && undistorter_ != nullptr) {
    spdlog::warn(
        "Gaussian mapper: the camera has lens distortion, so its keyframes carry a loss mask "
        "(the {} of {} pixels outside the undistorted image), which the CUDA trainer does not "
        "take yet: training on the CPU",
        static_cast<std::size_t>(camera.width()) * camera.height() - undistorter_->valid_pixels(),
        static_cast<std::size_t>(camera.width()) * camera.height());
  }
  if (cuda && options_.exposure.mode != ExposureMode::kOff) {
    spdlog::warn(
        "Gaussian mapper: exposure compensation ({}) is not in the CUDA trainer yet: training on "
        "the CPU",
        ExposureModeName(options_.exposure.mode));
  }
  if (cuda && undistorter_ == nullptr && options_.exposure.mode == ExposureMode::kOff) {
    trainer_ = MakeCudaTrainer(options_);
  } else {
    rasterizer_ = MakeCpuRasterizer(options_.rasterizer);
  }
  for (int variant = 0; variant < 4; ++variant) {
    TrainingLossOptions loss = options_.loss;
    loss.use_depth = loss.use_depth && (variant & 1) != 0;
    loss.use_semantic = loss.use_semantic && (variant & 2) != 0;
    losses_[variant] = std::make_unique<TrainingLoss>(loss);
  }
}

GaussianMapper::~GaussianMapper() = default;

GaussianMapper::Keyframe& GaussianMapper::FindKeyframe(std::uint32_t id) {
  const auto found = keyframe_index_.find(id);
  RGBDS_CHECK(found != keyframe_index_.end(), "Gaussian mapper: unknown keyframe id {}", id);
  return keyframes_[found->second];
}

const GaussianMapper::Keyframe& GaussianMapper::FindKeyframe(std::uint32_t id) const {
  const auto found = keyframe_index_.find(id);
  RGBDS_CHECK(found != keyframe_index_.end(), "Gaussian mapper: unknown keyframe id {}", id);
  return keyframes_[found->second];
}

bool GaussianMapper::HasKeyframe(std::uint32_t id) const { return keyframe_index_.count(id) != 0; }

Pose GaussianMapper::KeyframePose(std::uint32_t id) const { return FindKeyframe(id).T_world_cam; }

long long GaussianMapper::KeyframeUses(std::uint32_t id) const { return FindKeyframe(id).uses; }

std::size_t GaussianMapper::AddKeyframe(std::uint32_t id, const Pose& T_world_cam,
                                        const ImagePyramidInput& images) {
  RGBDS_CHECK(!HasKeyframe(id), "Gaussian mapper: keyframe id {} was already added", id);
  CheckKeyframePose(T_world_cam, "pose", id);
  const Clock::time_point start = Clock::now();
  Keyframe keyframe;
  keyframe.id = id;
  keyframe.T_world_cam = T_world_cam;
  BuildPyramid(keyframe, images);
  keyframe.added_at = iterations_;
  keyframes_.push_back(std::move(keyframe));
  keyframe_index_[id] = keyframes_.size() - 1;
  ReleaseImagesOverBudget(&keyframes_.back());
  const std::size_t seeded = Seed(keyframes_.back());
  counters_.seeded += seeded;
  counters_.training_seconds += SecondsSince(start);
  return seeded;
}

void GaussianMapper::UpdateKeyframePose(std::uint32_t id, const Pose& T_world_cam) {
  CheckKeyframePose(T_world_cam, "new pose", id);
  Keyframe& keyframe = FindKeyframe(id);
  const Pose correction = T_world_cam * keyframe.T_world_cam.inverse();
  keyframe.T_world_cam = T_world_cam;
  if (trainer_ != nullptr && newest_ != Newest::kHost) {
    // Move them where they are newest (the device), without copying the model across.
    trainer_->MoveAnchored(id, correction);
    newest_ = Newest::kDevice;
    return;
  }
  const Eigen::Matrix3d rotation = correction.linear();
  const Eigen::Vector3d translation = correction.translation();
  // In the culler's chunks, so that only the chunks holding moved Gaussians are refitted.
  const std::size_t n = model_.size();
  const std::size_t chunk_rows = culler_.chunk_rows();
  const std::size_t chunks = (n + chunk_rows - 1) / chunk_rows;
  moved_chunks_.assign(chunks, 0);
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
#pragma omp parallel for num_threads(team) schedule(static) if (n > 16384)
  for (std::size_t chunk = 0; chunk < chunks; ++chunk) {
    const std::size_t end = std::min(n, (chunk + 1) * chunk_rows);
    for (std::size_t i = chunk * chunk_rows; i < end; ++i) {
      if (model_.anchor_keyframe[i] != id) continue;
      const Eigen::Vector3d p(model_.position_x[i], model_.position_y[i], model_.position_z[i]);
      const Eigen::Vector3d moved = rotation * p + translation;
      model_.position_x[i] = static_cast<float>(moved.x());
      model_.position_y[i] = static_cast<float>(moved.y());
      model_.position_z[i] = static_cast<float>(moved.z());
      moved_chunks_[chunk] = 1;
    }
  }
  if (!culler_stale_ && culler_.rows() == n) culler_.RefitChunks(model_, moved_chunks_);
}

std::size_t GaussianMapper::PickKeyframe() {
  const std::size_t count = keyframes_.size();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (unit(random_) < options_.schedule.recent_probability) {
    const std::size_t window =
        std::min<std::size_t>(count, static_cast<std::size_t>(options_.schedule.recent_window));
    std::uniform_int_distribution<std::size_t> pick(count - window, count - 1);
    return pick(random_);
  }
  // The keyframe used least recently (never-used ones first, the oldest of equals first).
  std::size_t best = 0;
  for (std::size_t k = 1; k < count; ++k) {
    if (keyframes_[k].last_used < keyframes_[best].last_used) best = k;
  }
  return best;
}

int GaussianMapper::LevelFor(const Keyframe& keyframe) const {
  const int per_level = options_.schedule.coarse_uses_per_level;
  const int levels = options_.pyramid_levels;  // every pyramid's, also while it is released
  if (per_level == 0 || levels <= 1) return 0;
  const long long coarse_steps = keyframe.uses / per_level;
  return static_cast<int>(std::max<long long>(0, levels - 1 - coarse_steps));
}

TrainingLossTerms GaussianMapper::Step() {
  RGBDS_CHECK(!keyframes_.empty(), "Gaussian mapper: cannot train before the first keyframe");
  Keyframe& keyframe = keyframes_[PickKeyframe()];
  return TrainOn(keyframe, LevelFor(keyframe));
}

void GaussianMapper::Train(int iterations) {
  if (keyframes_.empty()) return;
  for (int k = 0; k < iterations; ++k) Step();
}

TrainingLossTerms GaussianMapper::StepOn(std::uint32_t id, int level) {
  Keyframe& keyframe = FindKeyframe(id);
  RGBDS_CHECK(level >= 0 && level < options_.pyramid_levels,
              "Gaussian mapper: level {} is outside the pyramid's 0 to {}", level,
              options_.pyramid_levels - 1);
  return TrainOn(keyframe, level);
}

void GaussianMapper::SetKeyframeImageSource(KeyframeImageSource source) {
  image_source_ = std::move(source);
  ReleaseImagesOverBudget(nullptr);
}

void GaussianMapper::BuildPyramid(Keyframe& keyframe, const ImagePyramidInput& images) {
  ImagePyramidOptions pyramid_options;
  pyramid_options.levels = options_.pyramid_levels;
  if (undistorter_ != nullptr) {
    ImagePyramidInput undistorted;
    undistorted.rgb = undistorter_->Colour(images.rgb);
    undistorted.depth = undistorter_->Nearest(images.depth);
    // The semantic colours name classes: never blended.
    undistorted.semantic_rgb = undistorter_->Nearest(images.semantic_rgb);
    undistorted.semantic_ids = undistorter_->Nearest(images.semantic_ids);
    undistorted.mask = undistorter_->mask();
    keyframe.pyramid = ImagePyramid::Build(camera_, undistorted, pyramid_options);
  } else {
    keyframe.pyramid = ImagePyramid::Build(camera_, images, pyramid_options);
  }
  keyframe.pyramid_bytes = PyramidBytes(keyframe.pyramid);
  keyframe.images_used_at = ++image_clock_;
  resident_image_bytes_ += keyframe.pyramid_bytes;
  ++resident_image_count_;
}

void GaussianMapper::UseImagesOf(Keyframe& keyframe) {
  if (keyframe.pyramid.levels() == 0) {
    RGBDS_CHECK(image_source_ != nullptr,
                "Gaussian mapper: the images of keyframe {} were released and there is no "
                "keyframe image source any more to reload them from",
                keyframe.id);
    try {
      BuildPyramid(keyframe, image_source_(keyframe.id));
    } catch (const std::exception& error) {
      ThrowError("Gaussian mapper: cannot reload the images of keyframe {}: {}", keyframe.id,
                 error.what());
    }
    ++counters_.keyframe_image_reloads;
  }
  keyframe.images_used_at = ++image_clock_;
  ReleaseImagesOverBudget(&keyframe);
}

void GaussianMapper::ReleaseImagesOverBudget(const Keyframe* in_use) {
  if (image_source_ == nullptr) return;
  while (resident_image_bytes_ > options_.keyframe_image_cache_bytes) {
    Keyframe* oldest = nullptr;
    for (Keyframe& keyframe : keyframes_) {
      if (&keyframe == in_use || keyframe.pyramid.levels() == 0) continue;
      if (oldest == nullptr || keyframe.images_used_at < oldest->images_used_at) oldest = &keyframe;
    }
    if (oldest == nullptr) return;  // the keyframe in use alone is over the budget
    resident_image_bytes_ -= oldest->pyramid_bytes;
    --resident_image_count_;
    oldest->pyramid = ImagePyramid();
    oldest->pyramid_bytes = 0;
    // The device copies go too, so that device memory follows the same budget.
    if (trainer_ != nullptr) trainer_->ReleaseKeyframeImages(oldest->id);
  }
}

TrainingLossTerms GaussianMapper::TrainOn(Keyframe& keyframe, int level_index) {
  const Clock::time_point start = Clock::now();
  UseImagesOf(keyframe);
  const ImagePyramidLevel& level = keyframe.pyramid.level(level_index);
  const RenderView view{level.camera, keyframe.T_world_cam.inverse()};
  TrainingLossTerms terms;
  if (model_.size() > 0 && trainer_ != nullptr) {
    SyncToDevice();
    terms = trainer_->Iterate(keyframe.id, level_index, level, view, iterations_);
    newest_ = Newest::kDevice;
  } else if (model_.size() > 0) {
    ForwardCulled(view, &render_);
    const bool exposure = options_.exposure.mode != ExposureMode::kOff;
    if (exposure) {
      raw_rgb_ = render_.rgb;
      keyframe.exposure.Apply(&render_.rgb);
    }
    const int variant = (level.depth.empty() ? 0 : 1) | (level.semantic.empty() ? 0 : 2);
    terms = losses_[variant]->Evaluate(render_, level.rgb, level.depth, level.semantic,
                                       &output_gradients_, level.mask);
    // Steps the keyframe's transform and turns the colour gradient into the raw render's.
    if (exposure)
      StepExposure(options_.exposure, raw_rgb_, &output_gradients_.rgb, &keyframe.exposure);
    // Between iterations the gradient arrays are all zero (the rows of the last one are cleared
    // after its step), so resizing them keeps them zero whatever the model did meanwhile.
    if (gradients_.position_x.size() != model_.size()) {
      gradients_.ResetFor(model_);
    } else {
      gradients_.ClearRows();  // an iteration that threw before its step left them
    }
    rasterizer_->Backward(model_, view, render_, output_gradients_, &gradients_);
    AccumulateDensifyStatistics(view);
    if (options_.sparse_updates && !gradients_.all_rows) {
      optimizer_.StepRows(&model_, gradients_, gradients_.rows);
      culler_.Refit(model_, gradients_.rows);
    } else {
      optimizer_.Step(&model_, gradients_);
      culler_stale_ = true;
    }
    gradients_.ClearRows();
  }
  ++keyframe.uses;
  keyframe.last_used = iterations_;
  ++iterations_;
  counters_.last_loss = terms;
  counters_.last_level = level_index;
  if (options_.densify.interval > 0 && iterations_ % options_.densify.interval == 0) {
    SyncToHost();
    DensifyAndPrune();
    ChangedOnHost();
  }
  counters_.training_seconds += SecondsSince(start);
  return terms;
}

void GaussianMapper::Render(const PinholeCamera& camera, const Pose& T_world_cam,
                            RenderOutput* output) {
  RGBDS_CHECK(IsFinitePose(T_world_cam), "Gaussian mapper: render pose is not finite");
  RenderModel(RenderView{camera, T_world_cam.inverse()}, output);
}

void GaussianMapper::RenderModel(const RenderView& view, RenderOutput* output) {
  if (trainer_ == nullptr) {
    ForwardCulled(view, output);
    return;
  }
  SyncToDevice();
  trainer_->Render(view, output);
}

void GaussianMapper::ForwardCulled(const RenderView& view, RenderOutput* output) {
  if (culler_stale_ || culler_.rows() != model_.size()) {
    culler_.Rebuild(model_);
    culler_stale_ = false;
  }
  culler_.Candidates(view, options_.rasterizer, &candidates_);
  rasterizer_->ForwardCandidates(model_, view, candidates_, output);
}

void GaussianMapper::SyncToHost() const {
  if (newest_ != Newest::kDevice) return;
  trainer_->Download(&model_, &optimizer_, {&gradient_sum_, &visible_count_, &last_visible_});
  newest_ = Newest::kBoth;
}

void GaussianMapper::SyncToDevice() {
  if (trainer_ == nullptr || newest_ != Newest::kHost) return;
  trainer_->Upload(model_, optimizer_, {&gradient_sum_, &visible_count_, &last_visible_});
  newest_ = Newest::kBoth;
}

void GaussianMapper::Export(const std::filesystem::path& folder, bool semantic_ply) const {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  RGBDS_CHECK(!error && std::filesystem::is_directory(folder), "cannot create map folder {} ({})",
              folder.string(), error ? error.message() : "a file of that name exists");
  SyncToHost();
  WriteGaussianPly(folder / "gaussians.ply", model_);
  const std::filesystem::path semantic = folder / "gaussians_semantic.ply";
  if (semantic_ply && options_.loss.use_semantic) {
    WriteSemanticGaussianPly(semantic, model_);
  } else {
    std::filesystem::remove(semantic, error);  // an earlier run's, no longer this map's
  }
}

GaussianMapperStats GaussianMapper::stats() const {
  GaussianMapperStats stats = counters_;
  stats.keyframes = keyframes_.size();
  stats.gaussians = model_.size();
  stats.iterations = iterations_;
  stats.keyframe_image_bytes = resident_image_bytes_;
  stats.keyframe_images_cached = resident_image_count_;
  return stats;
}

}  // namespace rgbds

#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"
#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/compute_device.h"
#include "rgbds/gaussian/exposure.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/image_pyramid.h"
#include "rgbds/gaussian/losses.h"
#include "rgbds/gaussian/rasterizer.h"
#include "rgbds/gaussian/view_culler.h"
#include "rgbds/io/undistortion.h"

namespace rgbds {

class ResidentTrainer;

// Which keyframe and pyramid level each training iteration uses (multi-level pyramid training).
//
// Keyframe: with probability `recent_probability` one of the `recent_window` newest keyframes
// (uniformly), otherwise the keyframe used least recently, so that every keyframe comes back
// at a steady rate whatever the sequence length (the oldest are never starved).
// Level: a keyframe's first `coarse_uses_per_level` uses are at the coarsest level L-1, the next
// as many at L-2, and so on; from then on every use is at level 0 (full resolution). With
// coarse_uses_per_level = 0 (or one level) every iteration is at full resolution: pyramid off.
struct TrainingSchedule {
  int recent_window = 3;
  double recent_probability = 0.5;
  int coarse_uses_per_level = 3;

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// Seeding of new Gaussians from a keyframe's RGB-D image (level 0).
struct SeedingOptions {
  // Pixels of the seeding grid (every stride-th pixel of every stride-th row). New Gaussians are
  // appended block by block (blocks of 16 x 16 grid pixels, row-major inside a block and among
  // blocks), so that consecutive rows lie close together in space (ViewCuller's chunks).
  int stride = 1;
  // A grid pixel is seeded where the current map does not explain it: its rendered alpha is below
  // `alpha_threshold`, or its rendered mean depth differs from the measured depth by more than
  // `depth_error_ratio` times the measured depth (in front of it or behind it).
  float alpha_threshold = 0.5f;
  float depth_error_ratio = 0.05f;
  // Initial radius = radius_scale * stride * depth / f (f the mean focal length): the footprint
  // of one grid cell at that depth, so neighbouring seeds overlap.
  float radius_scale = 0.5f;
  float initial_opacity = 0.9f;
  // A grid that follows the image (both off by default). Detail: a grid pixel whose own stride x
  // stride pixels vary in luminance by more than `detail_contrast` (max - min, 0..1) is replaced
  // by the grid of `detail_stride` (< stride) over those pixels, with radii to match. Flat: a
  // 2 stride x 2 stride cell that varies by less than `flat_contrast` gets one seed of twice the
  // radius instead of four. (Cells then are 2 stride wide for the block order.)
  int detail_stride = 0;  // 0 = off
  float detail_contrast = 0.1f;
  float flat_contrast = 0.0f;  // 0 = off
  // Error-driven: a grid pixel the map explains in alpha and depth is still seeded where its
  // rendered colour is off by more than this (max over channels, 0..1; 0 = off).
  float colour_error = 0.0f;

  void Check() const;
};

// Densify and prune (isotropic 3DGS rules), every `interval` iterations.
//   clone  mean view-space gradient > gradient_threshold and radius <= split_radius: a copy at
//          the same place (the optimiser then pulls the two apart)
//   split  the same gradient and radius > split_radius: `split_children` children drawn from the
//          Gaussian's own distribution, radius / split_shrink each, the parent removed
//   prune  opacity < prune_opacity; radius > max_radius; not visible in any view over the last
//          `visibility_window` iterations it could have been (its anchor's age counts)
// The view-space gradient of a Gaussian is |dL/d mu| projected onto the image plane and converted
// to pixels (times z / f), averaged over the iterations in which it was visible.
struct DensifyOptions {
  int interval = 100;  // 0 = never densify or prune
  float gradient_threshold = 0.002f;
  float split_radius = 0.02f;  // metres
  int split_children = 2;
  float split_shrink = 1.6f;
  float prune_opacity = 0.005f;
  float max_radius = 0.5f;       // metres
  int visibility_window = 1000;  // iterations
  // Contribution pruning: a Gaussian that was in view (on screen) in at least contribution_views
  // training views since the last pass, and whose largest contribution to one of them (the sum
  // of its blend weights T alpha over the view's pixels, in full-resolution pixels) stayed below
  // prune_contribution, is removed: it is hidden behind others or too faint to matter. 0 = off.
  // Needs a back-end that reports contributions (the CPU's); elsewhere it never fires.
  float prune_contribution = 0.0f;
  int contribution_views = 3;
  // Stop densifying when the model holds this many Gaussians; beyond it (after seeding) the
  // least opaque are pruned down to it.
  std::size_t max_gaussians = 2'000'000;

  void Check() const;
};

struct GaussianMapperOptions {
  int pyramid_levels = 3;
  int sh_degree = 0;
  TrainingSchedule schedule;
  SeedingOptions seeding;
  DensifyOptions densify;
  TrainingLossOptions loss;
  AdamOptions adam;
  RasterizerOptions rasterizer;
  // Per-keyframe exposure compensation (exposure.h); off by default.
  ExposureOptions exposure;
  // Training and rendering read only the Gaussians that can be in view (ViewCuller), and the
  // gradients, the optimiser step (AdamOptimizer::StepRows) and the densification statistics
  // cover only the Gaussians in view. Off: every iteration steps the whole model (the dense
  // optimiser, as the CUDA back-end does). Rendering is the same either way.
  bool sparse_updates = true;
  std::size_t cull_chunk_rows = 256;  // rows per ViewCuller chunk
  std::uint64_t seed = 1;             // keyframe sampling and split draws
  int threads = 0;                    // OpenMP threads of every stage (0 = OpenMP's default)
  // Where training and rendering run: kCuda keeps the model, the optimiser and the keyframe
  // images on the GPU across iterations (kAuto: CUDA where it can be used, see compute_device.h).
  ComputeDevice device = ComputeDevice::kCpu;
  // Memory of the keyframes' pyramids kept resident when the mapper can reload them (see
  // GaussianMapper::SetKeyframeImageSource); without a source it is not enforced.
  std::size_t keyframe_image_cache_bytes = std::size_t{1024} << 20;

  // The mapping defaults with the settings' Gaussian.* keys applied.
  static GaussianMapperOptions FromSettings(const GaussianOptions& settings);
  void Check() const;
};

// Counters and the last loss, for progress lines and logs.
struct GaussianMapperStats {
  std::size_t keyframes = 0;
  std::size_t gaussians = 0;
  long long iterations = 0;
  std::size_t seeded = 0;  // totals since construction
  std::size_t cloned = 0;
  std::size_t split = 0;
  std::size_t pruned = 0;
  std::size_t pruned_contribution = 0;     // of `pruned`, by the contribution rule
  TrainingLossTerms last_loss;             // of the last Step()
  int last_level = 0;                      // pyramid level of the last Step()
  double training_seconds = 0.0;           // wall time inside Step(), seeding and densification
  std::size_t keyframe_image_bytes = 0;    // memory of the resident keyframes' pyramids
  std::size_t keyframe_images_cached = 0;  // keyframes whose pyramids are resident
  std::size_t keyframe_image_reloads = 0;  // pyramids rebuilt from the source (total)
};

// The images of Gaussian keyframe `id`, as they were given to AddKeyframe / RestoreKeyframe
// (GaussianMapper::SetKeyframeImageSource).
using KeyframeImageSource = std::function<ImagePyramidInput(std::uint32_t id)>;

// A keyframe of the mapper without its images: what a saved map keeps of it (gaussian_map_io.h).
struct GaussianKeyframeState {
  std::uint32_t id = 0;
  Pose T_world_cam = Pose::Identity();
  long long uses = 0;        // training iterations it was picked for
  long long last_used = -1;  // iteration of its last use (-1: never)
  long long added_at = 0;    // the iteration count when it was added
  Exposure exposure;         // its colour transform (identity unless exposure is on)
};

// What continued training needs besides the model and the keyframes, so that it goes on as it
// would have without the save (gaussian_map_io.h).
struct GaussianTrainingState {
  long long iterations = 0;  // training iterations so far
  // Densification statistics, one row per Gaussian (see DensifyOptions).
  std::vector<float> gradient_sum;
  std::vector<std::uint32_t> visible_count;
  std::vector<long long> last_visible;
  // The contribution statistics since the last pass (DensifyOptions::prune_contribution): the
  // largest per-view contribution and the views counted. Empty in maps saved before them (read
  // as no view counted).
  std::vector<float> contribution_max;
  std::vector<std::uint32_t> contribution_views;
  std::string random_state;  // the keyframe and split sampler (std::mt19937_64's operator<<)
  std::size_t seeded = 0;    // the totals of GaussianMapperStats
  std::size_t cloned = 0;
  std::size_t split = 0;
  std::size_t pruned = 0;
  std::size_t pruned_contribution = 0;
  // The optimiser: completed steps and the moments of its arrays in AdamOptimizer's slot order
  // (position x, y, z, log_radius, opacity_logit, sh_dc, sh_rest, semantic). Saved with the map;
  // RestoreModel does not install them yet (see there).
  long long optimizer_step = 0;
  std::array<std::vector<float>, 8> first_moment;
  std::array<std::vector<float>, 8> second_moment;
  // Per Gaussian, the step its moments are current at (AdamOptimizer::moment_steps); empty:
  // every row's are current (maps saved before sparse steps).
  std::vector<long long> moment_step;
};

// GaussianMapping's algorithm, with no thread inside (see GaussianMappingThread for the thread):
// keyframes with their image pyramids and poses, the Gaussian model, its optimiser and the
// rasterizer. Every Gaussian is anchored to the keyframe that seeded it; moving a keyframe moves
// its Gaussians rigidly. Not thread-safe: one thread at a time.
//
// Keyframe images. Every keyframe keeps its pyramids (~12 MB at 640x480 with semantics) until
// they are released: with a keyframe image source set, whenever the resident pyramids exceed
// options().keyframe_image_cache_bytes those of the keyframes used least recently (added,
// restored or trained on) are released, never the one in use, and a released keyframe that is
// trained on again gets its images from the source and its pyramids rebuilt. The pyramids are a
// deterministic function of the images, so training goes on exactly as without the release when
// the source returns the images the keyframe was added with. Without a source nothing is ever
// released and the memory grows with the keyframe count (stats() reports it either way).
class GaussianMapper {
 public:
  // `camera`: intrinsics of every keyframe's level-0 images. A camera with lens distortion gets
  // its keyframes undistorted (Undistorter: colour bilinearly, depth and labels by nearest
  // neighbour, computed once) and the map lives in the undistorted pinhole twin: camera() is
  // that twin, renders are pinhole renders with the same intrinsics, and the pixels outside the
  // undistorted image take part in no loss. Training with a loss mask runs on the CPU (the CUDA
  // trainer takes none yet; a warning says so).
  GaussianMapper(const PinholeCamera& camera, const GaussianMapperOptions& options);
  ~GaussianMapper();

  // The pinhole the map is trained and rendered in (the input camera without distortion).
  const PinholeCamera& camera() const { return camera_; }
  // Whether keyframe images are undistorted on the way in.
  bool undistorts() const { return undistorter_ != nullptr; }
  // The colour transform keyframe `id` was trained with (identity with exposure off), and that
  // transform applied to a render's colour: how a view near that keyframe in time is shown as its
  // camera would have recorded it. Throws rgbds::Error for an unknown id.
  const Exposure& KeyframeExposure(std::uint32_t id) const;
  void ApplyExposure(std::uint32_t id, RenderOutput* output) const;
  // Of `keyframe_frames` (a keyframe id and the sequence frame it was made from, per keyframe of
  // this mapper), the id whose frame is nearest to `frame` (ties: the earlier frame); nullopt
  // when the list is empty. The exposure an evaluation render of `frame` is shown with.
  static std::optional<std::uint32_t> NearestKeyframe(
      const std::vector<std::pair<std::uint32_t, std::size_t>>& keyframe_frames, std::size_t frame);
  // A render of sequence frame `frame` shown with the exposure of the keyframe nearest to it in
  // time (NearestKeyframe of `keyframe_frames`); nothing with exposure off or no keyframe.
  void ApplyNearestExposure(
      const std::vector<std::pair<std::uint32_t, std::size_t>>& keyframe_frames, std::size_t frame,
      RenderOutput* output) const;
  const GaussianMapperOptions& options() const { return options_; }
  // The device it runs on (options().device resolved: kCpu or kCuda).
  ComputeDevice device() const {
    return trainer_ != nullptr ? ComputeDevice::kCuda : ComputeDevice::kCpu;
  }

  // Adds keyframe `id` (unique; any number) at camera-to-world pose T_world_cam, builds its
  // pyramids and seeds Gaussians where the map does not yet explain its view. Returns the number
  // of Gaussians seeded. Throws rgbds::Error for a duplicate id, images of the wrong size or
  // type, or a non-finite pose.
  std::size_t AddKeyframe(std::uint32_t id, const Pose& T_world_cam,
                          const ImagePyramidInput& images);

  // Where released keyframes' images come from (empty: none, nothing is released). Called from
  // the thread that uses the mapper; what it throws reaches the caller of Step() / StepOn() as
  // an rgbds::Error naming the keyframe. Releases at once what is over the budget.
  void SetKeyframeImageSource(KeyframeImageSource source);

  // Moves keyframe `id` to T_world_cam, and every Gaussian anchored to it by the same rigid
  // correction C = T_new T_old^-1 (positions only: the Gaussians are isotropic, and SH bands
  // above degree 0 are not rotated, which is exact for the default degree 0). Throws for an
  // unknown id.
  void UpdateKeyframePose(std::uint32_t id, const Pose& T_world_cam);

  bool HasKeyframe(std::uint32_t id) const;
  Pose KeyframePose(std::uint32_t id) const;       // throws for an unknown id
  long long KeyframeUses(std::uint32_t id) const;  // training iterations on it so far

  // One training iteration: pick a keyframe and level, render, loss, backward, Adam; densify and
  // prune when due. Returns the loss of this iteration. Throws rgbds::Error when there is no
  // keyframe.
  TrainingLossTerms Step();
  // `iterations` Step()s (none when there is no keyframe yet).
  void Train(int iterations);
  // One iteration on a given keyframe and level (benchmarks and tests; Step() picks its own).
  TrainingLossTerms StepOn(std::uint32_t id, int level);

  // Renders the map at any camera and camera-to-world pose.
  void Render(const PinholeCamera& camera, const Pose& T_world_cam, RenderOutput* output);

  // Writes gaussians.ply into `folder` (created if missing), and with `semantic_ply`
  // gaussians_semantic.ply (the semantic colours as the 3DGS colour, for 3DGS viewers; as large
  // as gaussians.ply) when the map is trained with the semantic loss. The semantics are in the
  // map database (and gaussians.ply's extra properties) either way.
  void Export(const std::filesystem::path& folder, bool semantic_ply = false) const;

  // The model (on CUDA, copied back from the device first when training changed it there).
  const GaussianModel& model() const {
    SyncToHost();
    return model_;
  }
  GaussianMapperStats stats() const;

  // --- Saving and restoring (gaussian_map_io.h) ---

  // The keyframes in the order they were added.
  std::vector<GaussianKeyframeState> KeyframeStates() const;
  // A copy of the training state (the densification statistics and the optimiser's moments:
  // about 18 floats per Gaussian at SH degree 0).
  GaussianTrainingState TrainingState() const;
  // Adds a saved keyframe: builds its pyramids from `images` (reloaded by the caller) but, unlike
  // AddKeyframe, seeds nothing, since the restored model already covers it (with a keyframe image
  // source, what is then over the cache budget is released). Throws rgbds::Error
  // as AddKeyframe does (duplicate id, images of the wrong size or type, a pose that is not a
  // finite rigid transform).
  void RestoreKeyframe(const GaussianKeyframeState& keyframe, const ImagePyramidInput& images);
  // Replaces the model with `model` (its parameters and anchors; the mapper keeps its own
  // capacity) and, with `state`, the iteration count, densification statistics, sampler and
  // totals, so that keyframe sampling, the coarse-to-fine schedule, densification and pruning go
  // on as before the save, and the optimiser's step and moments, so that training continues
  // exactly as it would have without the save. Without `state` the optimiser and the training
  // statistics restart (densification waits for fresh gradients). Throws rgbds::Error for a
  // model of another SH degree than options().sh_degree, more Gaussians than
  // options().densify.max_gaussians, arrays of inconsistent sizes, or a state whose rows do not
  // match the model or whose sampler state does not parse.
  void RestoreModel(const GaussianModel& model, const GaussianTrainingState* state = nullptr);

 private:
  struct Keyframe {
    std::uint32_t id = 0;
    Pose T_world_cam;
    ImagePyramid pyramid;           // no levels while released
    std::size_t pyramid_bytes = 0;  // 0 while released
    long long uses = 0;             // training iterations it was picked for
    long long last_used = -1;       // iteration of its last use
    long long added_at = 0;         // iteration count when it was added
    // Recency of its images (image_clock_ when it was last added, restored or trained on): the
    // cache releases the smallest first. Unlike last_used, a new keyframe counts as recent.
    long long images_used_at = 0;
    Exposure exposure;
  };

  Keyframe& FindKeyframe(std::uint32_t id);
  const Keyframe& FindKeyframe(std::uint32_t id) const;
  std::size_t PickKeyframe();
  int LevelFor(const Keyframe& keyframe) const;
  // Builds the pyramids of a new or restored keyframe, or rebuilds those of a released one.
  void BuildPyramid(Keyframe& keyframe, const ImagePyramidInput& images);
  // Makes `keyframe` the most recently used, reloading its images if they were released, then
  // releases what is over the cache budget (never `keyframe` itself).
  void UseImagesOf(Keyframe& keyframe);
  void ReleaseImagesOverBudget(const Keyframe* in_use);
  TrainingLossTerms TrainOn(Keyframe& keyframe, int level);
  std::size_t Seed(const Keyframe& keyframe);
  void RenderModel(const RenderView& view, RenderOutput* output);
  // The CPU forward pass of `view` over the culler's candidates (rebuilding the culler first
  // when the model changed shape).
  void ForwardCulled(const RenderView& view, RenderOutput* output);
  void AccumulateDensifyStatistics(const RenderView& view);
  void DensifyAndPrune();
  // Removes the `count` least opaque Gaussians (making room under the budget).
  void PruneLeastOpaque(std::size_t count);
  // Model, optimiser moments and densification statistics together; returns the first new row.
  std::size_t AppendAll(std::size_t count);
  void CompactAll(const std::vector<bool>& keep);

  // With a resident trainer (CUDA) the model, the optimiser and the statistics exist twice; these
  // bring the stale side up to date. Host code that changes them calls SyncToHost() first and
  // ChangedOnHost() after; the trainer's changes mark the device side newer.
  enum class Newest { kBoth, kHost, kDevice };
  void SyncToHost() const;
  void SyncToDevice();
  void ChangedOnHost() {
    if (trainer_ != nullptr) newest_ = Newest::kHost;
  }

  std::unique_ptr<Undistorter> undistorter_;  // null for an undistorted input camera
  PinholeCamera camera_;
  GaussianMapperOptions options_;
  // Mutable: the host copies of what a resident trainer may hold newer; const readers
  // (model(), Export, TrainingState) refresh them.
  mutable GaussianModel model_;
  mutable AdamOptimizer optimizer_;
  std::unique_ptr<Rasterizer> rasterizer_;
  std::unique_ptr<ResidentTrainer> trainer_;  // null on the CPU
  mutable Newest newest_ = Newest::kBoth;
  FloatImage raw_rgb_;  // the render's colour before the keyframe's exposure (exposure on)
  // The loss with the terms a keyframe's images allow: index bit 0 = depth, bit 1 = semantic
  // (each also subject to options_.loss).
  std::array<std::unique_ptr<TrainingLoss>, 4> losses_;
  std::vector<Keyframe> keyframes_;  // in insertion order
  std::unordered_map<std::uint32_t, std::size_t> keyframe_index_;
  KeyframeImageSource image_source_;  // empty: keyframe images are never released
  std::size_t resident_image_bytes_ = 0;
  std::size_t resident_image_count_ = 0;
  long long image_clock_ = 0;  // incremented by every use of a keyframe's images
  std::mt19937_64 random_;

  // Per-Gaussian densification statistics, rows like the model's.
  mutable std::vector<float> gradient_sum_;  // sum of view-space gradient norms while visible
  mutable std::vector<std::uint32_t> visible_count_;
  mutable std::vector<long long> last_visible_;  // iteration it was last visible (creation counts)
  // Largest per-view contribution and views on screen since the last pass (CPU only).
  mutable std::vector<float> contribution_max_;
  mutable std::vector<std::uint32_t> contribution_views_;

  // The culler over model_'s rows (CPU only); stale after rows were added, removed or moved at
  // large, rebuilt before its next use.
  ViewCuller culler_;
  bool culler_stale_ = true;

  // Reused buffers.
  std::vector<std::uint32_t> candidates_;
  std::vector<std::uint8_t> moved_chunks_;
  std::vector<std::uint8_t> decisions_;  // densify and prune, per Gaussian
  RenderOutput render_;
  RenderOutputGradients output_gradients_;
  GaussianGradients gradients_;

  long long iterations_ = 0;
  GaussianMapperStats counters_;
};

}  // namespace rgbds

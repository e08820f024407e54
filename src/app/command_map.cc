#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/clock.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/gaussian_mapping_thread.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds::app {
namespace {

using Clock = SteadyClock;

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;

struct MapArguments {
  DatasetArguments dataset;
  std::string out_dir;
  std::string poses;           // "gt" or a TUM trajectory file
  std::size_t max_frames = 0;  // 0 = every frame
  bool no_semantic = false;
  bool depth_exr = false;
  bool semantic_ply = false;
  std::uint64_t seed = 1;
  int threads = 0;
  int iterations_per_keyframe = -1;  // -1 = Gaussian.iterationsPerKeyframe
  int final_iterations = -1;         // -1 = Gaussian.finalIterations
  bool no_eval = false;
  std::size_t render_every = 1;
  std::string keyframes;  // a TUM file whose timestamps pick the keyframes (empty: the rule)
  std::string device = "auto";
};

// The pose of every frame of the mapped range, std::nullopt where there is none.
using FramePoses = std::vector<std::optional<Pose>>;

FramePoses GroundTruthPoses(const Dataset& dataset, std::size_t frames) {
  FramePoses poses(frames);
  for (std::size_t index = 0; index < frames; ++index) poses[index] = dataset.ground_truth(index);
  const std::size_t found = static_cast<std::size_t>(
      std::count_if(poses.begin(), poses.end(), [](const auto& pose) { return pose.has_value(); }));
  RGBDS_CHECK(found > 0,
              "dataset {} has no ground-truth pose for any of its {} frames mapped, expected "
              "--poses gt to find some (give a TUM trajectory with --poses FILE instead)",
              dataset.root().string(), frames);
  if (found < frames) {
    spdlog::warn("{} of {} frames of {} have no ground-truth pose; they are skipped",
                 frames - found, frames, dataset.root().string());
  }
  return poses;
}

// Each frame gets the pose of the trajectory nearest to its timestamp, when within
// `max_time_difference` seconds.
FramePoses AssociatedPoses(const Dataset& dataset, std::size_t frames,
                           const std::filesystem::path& path, double max_time_difference) {
  const Trajectory trajectory = ReadTumTrajectory(path);
  RGBDS_CHECK(!trajectory.empty(), "poses file {} holds no poses, expected a TUM trajectory",
              path.string());
  // Indices sorted by time, the file order breaking ties. Sorting the poses themselves with
  // std::stable_sort would crash: libstdc++'s temporary buffer ignores the over-alignment of
  // Eigen's fixed-size members under -march=native.
  std::vector<std::size_t> order(trajectory.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&trajectory](std::size_t a, std::size_t b) {
    return trajectory[a].timestamp < trajectory[b].timestamp ||
           (trajectory[a].timestamp == trajectory[b].timestamp && a < b);
  });
  FramePoses poses(frames);
  std::size_t found = 0;
  for (std::size_t index = 0; index < frames; ++index) {
    const double timestamp = dataset.timestamp(index);
    const auto after = std::lower_bound(
        order.begin(), order.end(), timestamp,
        [&trajectory](std::size_t k, double time) { return trajectory[k].timestamp < time; });
    const StampedPose* nearest = nullptr;
    if (after != order.end()) nearest = &trajectory[*after];
    if (after != order.begin()) {
      const StampedPose& before = trajectory[*(after - 1)];
      if (nearest == nullptr || timestamp - before.timestamp < nearest->timestamp - timestamp) {
        nearest = &before;
      }
    }
    if (std::abs(nearest->timestamp - timestamp) <= max_time_difference) {
      poses[index] = nearest->T_world_cam;
      ++found;
    }
  }
  RGBDS_CHECK(found > 0,
              "poses file {}: none of its {} poses (timestamps {:.6f} to {:.6f} s) is within "
              "{} s of a frame of dataset {} (timestamps {:.6f} to {:.6f} s), expected poses "
              "of this sequence",
              path.string(), trajectory.size(), trajectory[order.front()].timestamp,
              trajectory[order.back()].timestamp, max_time_difference, dataset.root().string(),
              dataset.timestamp(0), dataset.timestamp(frames - 1));
  if (found < frames) {
    spdlog::warn("{} of {} frames have no pose in {} within {} s; they are skipped", frames - found,
                 frames, path.string(), max_time_difference);
  }
  return poses;
}

// Gaussian.keyframeEvery / keyframeTranslation / keyframeRotation: a frame becomes a keyframe
// when any enabled rule fires (the first frame always does).
class KeyframeRule {
 public:
  explicit KeyframeRule(const GaussianOptions& options) : options_(options) {}

  bool IsKeyframe(std::size_t index, const Pose& T_world_cam) const {
    if (!last_index_) return true;
    if (options_.keyframe_every > 0 &&
        index - *last_index_ >= static_cast<std::size_t>(options_.keyframe_every)) {
      return true;
    }
    if (options_.keyframe_translation > 0.0 &&
        (T_world_cam.translation() - last_pose_.translation()).norm() >
            options_.keyframe_translation) {
      return true;
    }
    if (options_.keyframe_rotation > 0.0) {
      const Eigen::AngleAxisd rotation(last_pose_.linear().transpose() * T_world_cam.linear());
      if (rotation.angle() * kDegreesPerRadian > options_.keyframe_rotation) return true;
    }
    return false;
  }

  void Taken(std::size_t index, const Pose& T_world_cam) {
    last_index_ = index;
    last_pose_ = T_world_cam;
  }

 private:
  GaussianOptions options_;
  std::optional<std::size_t> last_index_;
  Pose last_pose_ = Pose::Identity();
};

// The mapper's figures lag the frames read by the queue's length: both keyframe counts show.
std::string ProgressDetails(const GaussianMapperStats& stats, std::size_t keyframes_sent) {
  const std::string rate = stats.training_seconds > 0.0
                               ? fmt::format("{:.1f} it/s", static_cast<double>(stats.iterations) /
                                                                stats.training_seconds)
                               : "- it/s";
  return fmt::format("keyframes {}/{} mapped  Gaussians {}  {}  loss {:.4f}", stats.keyframes,
                     keyframes_sent, stats.gaussians, rate, stats.last_loss.total);
}

void WriteTiming(const std::filesystem::path& path, const GaussianMapperStats& stats,
                 std::size_t frames, double wall_seconds, std::optional<double> peak_memory_mb,
                 ExposureMode exposure) {
  nlohmann::json timing = {
      {"mapping_iterations", stats.iterations}, {"mapping_seconds", stats.training_seconds},
      {"keyframes_mapped", stats.keyframes},    {"frames", frames},
      {"wall_seconds", wall_seconds},           {"exposure", ExposureModeName(exposure)}};
  if (peak_memory_mb) timing["peak_memory_mb"] = *peak_memory_mb;
  WriteFileAtomically(path, [&timing](std::ostream& file) { file << timing.dump(2) << "\n"; });
}

int RunMap(const MapArguments& arguments) {
  const Clock::time_point start = Clock::now();

  // Everything is read and checked before any mapping starts, so that a bad argument fails in
  // seconds rather than after the run.
  std::optional<Settings> settings;
  const std::unique_ptr<Dataset> dataset = arguments.dataset.Open(&settings);
  // Without --config: the settings' defaults (the dataset gave the camera).
  const Settings effective_settings = settings.value_or(Settings{});
  const GaussianOptions& gaussian = effective_settings.gaussian;
  GaussianMapperOptions mapper_options = GaussianMapperOptions::FromSettings(gaussian);
  mapper_options.seed = arguments.seed;
  mapper_options.threads = arguments.threads;
  mapper_options.device = ResolveDeviceArgument(arguments.device);
  if (arguments.no_semantic) {
    mapper_options.loss.use_semantic = false;
  } else if (mapper_options.loss.use_semantic && !dataset->has_semantics()) {
    spdlog::warn("dataset {} has no semantic images; mapping without the semantic loss",
                 dataset->root().string());
    mapper_options.loss.use_semantic = false;
  }
  const bool use_semantic = mapper_options.loss.use_semantic;
  auto mapper = std::make_unique<GaussianMapper>(dataset->camera(), mapper_options);

  GaussianMappingThreadOptions thread_options;
  thread_options.queue_capacity = 4;
  thread_options.iterations_per_keyframe = arguments.iterations_per_keyframe >= 0
                                               ? arguments.iterations_per_keyframe
                                               : gaussian.iterations_per_keyframe;
  const int final_iterations =
      arguments.final_iterations >= 0 ? arguments.final_iterations : gaussian.final_iterations;

  const std::size_t frames =
      arguments.max_frames > 0 ? std::min(arguments.max_frames, dataset->size()) : dataset->size();
  const FramePoses poses = arguments.poses == "gt"
                               ? GroundTruthPoses(*dataset, frames)
                               : AssociatedPoses(*dataset, frames, arguments.poses,
                                                 effective_settings.dataset.max_time_difference);
  std::optional<RunEvaluationOptions> evaluation_options;
  if (!arguments.no_eval) evaluation_options = EvaluationArguments{}.Options(settings);
  const std::filesystem::path out_dir = arguments.out_dir;
  const std::filesystem::path renders_dir = PrepareOutputFolder(out_dir);

  // Stream the sequence: the main thread reads keyframe images while the mapping thread trains.
  GaussianMappingThread mapping(std::move(mapper), thread_options);
  KeyframeRule keyframe_rule(gaussian);
  // --keyframes: the frames of a run's keyframes.txt (matched by timestamp), e.g. to map at the
  // ground-truth poses exactly the keyframes that `run` mapped at its estimated ones.
  std::optional<std::vector<bool>> chosen_keyframes;
  if (!arguments.keyframes.empty()) {
    const Trajectory chosen = ReadTumTrajectory(arguments.keyframes);
    chosen_keyframes.emplace(frames, false);
    std::size_t matched = 0;
    for (std::size_t index = 0; index < frames; ++index) {
      for (const StampedPose& keyframe : chosen) {
        if (std::abs(keyframe.timestamp - dataset->timestamp(index)) <=
            effective_settings.dataset.max_time_difference) {
          (*chosen_keyframes)[index] = true;
          ++matched;
          break;
        }
      }
    }
    RGBDS_CHECK(matched > 0,
                "--keyframes {}: none of its {} timestamps is within {} s of a mapped frame, "
                "expected keyframes of this sequence",
                arguments.keyframes, chosen.size(), effective_settings.dataset.max_time_difference);
  }
  Trajectory trajectory;
  Trajectory keyframes;
  ProgressMeter progress("map", frames);
  for (std::size_t index = 0; index < frames; ++index) {
    if (poses[index]) {
      const Pose& T_world_cam = *poses[index];
      trajectory.push_back({dataset->timestamp(index), T_world_cam});
      if (chosen_keyframes ? (*chosen_keyframes)[index]
                           : keyframe_rule.IsKeyframe(index, T_world_cam)) {
        keyframe_rule.Taken(index, T_world_cam);
        keyframes.push_back({dataset->timestamp(index), T_world_cam});
        const FrameData frame = dataset->Load(index);
        ImagePyramidInput images;
        images.rgb = frame.rgb;
        images.depth = frame.depth;
        if (use_semantic) {
          images.semantic_rgb = frame.semantic_rgb;
          images.semantic_ids = frame.semantic_ids;
        }
        mapping.AddKeyframe(static_cast<std::uint32_t>(index), T_world_cam, images);
      }
    }
    progress.Update(index + 1, ProgressDetails(mapping.stats(), keyframes.size()));
  }
  fmt::print(stderr, "map: final refinement, {} iterations over {} keyframes\n", final_iterations,
             keyframes.size());
  // The refinement runs on the mapping thread while Finish() waits: its progress is polled.
  ProgressMeter refine("refine", static_cast<std::size_t>(std::max(final_iterations, 0)),
                       "iteration");
  const long long refine_base = mapping.stats().iterations;
  WithProgressPolling(
      [&] { mapping.Finish(final_iterations); },
      [&] {
        const GaussianMapperStats now = mapping.stats();
        const long long done =
            std::clamp<long long>(now.iterations - refine_base, 0, final_iterations);
        refine.Update(static_cast<std::size_t>(done), ProgressDetails(now, keyframes.size()));
      });
  const GaussianMapperStats stats = mapping.stats();
  RemoveEarlierRenders(renders_dir);

  // Outputs, rendered from the final map.
  std::size_t rendered = 0;
  mapping.WithMapper([&](GaussianMapper& final_map) {
    final_map.Export(out_dir, arguments.semantic_ply);
    std::vector<std::size_t> render_frames;
    for (std::size_t index = 0; index < frames; ++index) {
      if (poses[index] && index % arguments.render_every == 0) render_frames.push_back(index);
    }
    // Keyframe ids are frame indices here.
    std::vector<std::pair<std::uint32_t, std::size_t>> keyframe_frames;
    for (const GaussianKeyframeState& keyframe : final_map.KeyframeStates()) {
      keyframe_frames.emplace_back(keyframe.id, keyframe.id);
    }
    RenderOutput output;
    ProgressMeter render_progress("render", render_frames.size());
    for (const std::size_t index : render_frames) {
      final_map.Render(dataset->camera(), *poses[index], &output);
      final_map.ApplyNearestExposure(keyframe_frames, index, &output);
      WriteRenderedFrame(renders_dir, index, output, effective_settings.rgbd.depth_map_factor,
                         RenderedFiles{arguments.depth_exr, use_semantic});
      ++rendered;
      render_progress.Update(rendered);
    }
  });
  WriteTumTrajectory(out_dir / "trajectory.txt", trajectory);
  WriteTumTrajectory(out_dir / "keyframes.txt", keyframes);
  const std::optional<double> peak_memory_mb = PeakResidentMegabytes();
  WriteTiming(out_dir / "timing.json", stats, trajectory.size(), SecondsSince(start),
              peak_memory_mb, mapper_options.exposure.mode);
  fmt::print(
      "map: wrote gaussians.ply, {}trajectory.txt, keyframes.txt, timing.json and {} rendered "
      "frame{} to {} ({:.0f} MB)\n",
      use_semantic && arguments.semantic_ply ? "gaussians_semantic.ply, " : "", rendered,
      rendered == 1 ? "" : "s", out_dir.string(), static_cast<double>(FolderBytes(out_dir)) / 1e6);

  if (evaluation_options) {
    EvaluateAndPrint(RunFolder::Read(out_dir), *dataset, *evaluation_options);
  }

  const double seconds = stats.training_seconds;
  auto per_second = [seconds](double count) {
    return seconds > 0.0 ? fmt::format("{:.2f}", count / seconds) : std::string("n/a");
  };
  std::string memory = "peak RSS n/a";
  if (peak_memory_mb) {
    memory = fmt::format("peak RSS {:.1f} MB", *peak_memory_mb);
    if (stats.gaussians > 0) {
      memory += fmt::format(
          " ({:.0f} bytes per Gaussian: peak RSS / Gaussians, so every buffer "
          "and image counts)",
          *peak_memory_mb * 1024.0 * 1024.0 / static_cast<double>(stats.gaussians));
    }
  }
  fmt::print(
      "map: {} frames mapped, {} keyframes, {} Gaussians, {} iterations in {:.2f} s of "
      "mapping: {} frames/s, {} iterations/s; {}\n",
      trajectory.size(), stats.keyframes, stats.gaussians, stats.iterations, seconds,
      per_second(static_cast<double>(trajectory.size())),
      per_second(static_cast<double>(stats.iterations)), memory);
  return 0;
}

}  // namespace

Action RegisterMapCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "map",
      "Build a Gaussian map of a sequence at known poses (ground truth or a TUM trajectory): "
      "keyframes are mapped on a thread while frames are read, then the final map is exported, "
      "rendered at every frame with a pose and evaluated");
  auto arguments = std::make_shared<MapArguments>();
  arguments->dataset.AddTo(*command);
  command->get_option("--config")->required();
  command
      ->add_option("--out", arguments->out_dir,
                   "Run folder (created if missing; a previous run's outputs in it are replaced)")
      ->required();
  command
      ->add_option("--poses", arguments->poses,
                   "gt (the dataset's ground truth) or a TUM trajectory file (timestamp tx ty tz "
                   "qx qy qz qw, camera-to-world) matched to frames by timestamp within "
                   "Dataset.maxTimeDifference")
      ->required();
  command->add_option("--max-frames", arguments->max_frames, "Map the first N frames (0 = all)")
      ->capture_default_str();
  command->add_flag("--no-semantic", arguments->no_semantic, "Map without the semantic loss");
  AddOptionalOutputFlags(*command, &arguments->semantic_ply, &arguments->depth_exr);
  command->add_option("--seed", arguments->seed, "Mapper seed (keyframe sampling, splits)")
      ->capture_default_str();
  AddDeviceOption(*command, &arguments->device);
  command->add_option("--threads", arguments->threads, "Mapper threads (0 = all cores)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  command
      ->add_option("--iterations-per-keyframe", arguments->iterations_per_keyframe,
                   "Optimiser steps after each keyframe (default: Gaussian.iterationsPerKeyframe)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  command
      ->add_option("--final-iterations", arguments->final_iterations,
                   "Refinement steps after the last frame (default: Gaussian.finalIterations)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  command->add_option("--keyframes", arguments->keyframes,
                      "Map exactly the frames of this TUM file's timestamps as keyframes (e.g. a "
                      "run's keyframes.txt) instead of the Gaussian.keyframe* rule");
  command->add_flag("--no-eval", arguments->no_eval, "Skip the evaluation (metrics.json)");
  command
      ->add_option("--render-every", arguments->render_every,
                   "Render the frames whose index is a multiple of N")
      ->check(CLI::Range(std::size_t{1}, std::numeric_limits<std::size_t>::max()))
      ->capture_default_str();
  return [arguments]() { return RunMap(*arguments); };
}

}  // namespace rgbds::app

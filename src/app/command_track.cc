// `rgbds_slam track`: the Tracking and LocalMapping threads on a sequence (no Gaussian mapping),
// writing the trajectory, the keyframes, the sparse map, per-frame statistics and the ATE.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/eval/timing_summary.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/slam/global_bundle_adjustment.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/slam_threads.h"
#include "rgbds/slam/tracker.h"

namespace rgbds::app {
namespace {

using Clock = std::chrono::steady_clock;

struct TrackArguments {
  DatasetArguments dataset;
  std::string out_dir;
  std::size_t max_frames = 0;
  bool sequential = false;
  bool no_eval = false;
  int final_ba_iterations = 20;
};

void WriteFrameStatistics(const std::filesystem::path& path,
                          const std::vector<slam::FrameTrackingStats>& frames) {
  WriteFileAtomically(path, [&frames](std::ostream& file) {
    file << "frame,timestamp,state,features,features_with_depth,matches,keyframe,relocalised,"
            "new_map,extraction_ms,tracking_ms,total_ms\n";
    for (const slam::FrameTrackingStats& stats : frames) {
      file << fmt::format("{},{:.6f},{},{},{},{},{},{},{},{:.3f},{:.3f},{:.3f}\n",
                          stats.frame_index, stats.timestamp, slam::TrackingStateName(stats.state),
                          stats.features, stats.features_with_depth, stats.matches,
                          stats.keyframe ? 1 : 0, stats.relocalised ? 1 : 0, stats.new_map ? 1 : 0,
                          stats.extraction_ms, stats.tracking_ms,
                          stats.extraction_ms + stats.tracking_ms);
    }
  });
}

// The sparse map as a PLY point cloud (x y z and the number of observing keyframes).
void WritePointCloud(const std::filesystem::path& path,
                     const std::vector<std::shared_ptr<slam::MapPoint>>& points) {
  WriteFileAtomically(path, [&points](std::ostream& file) {
    file << "ply\nformat binary_little_endian 1.0\ncomment RGBDS-SLAM sparse map\n"
         << "element vertex " << points.size() << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property uchar observations\nend_header\n";
    for (const auto& point : points) {
      const float xyz[3] = {static_cast<float>(point->p_world.x()),
                            static_cast<float>(point->p_world.y()),
                            static_cast<float>(point->p_world.z())};
      const auto observations =
          static_cast<unsigned char>(std::min<std::size_t>(point->observations.size(), 255));
      file.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
      file.write(reinterpret_cast<const char*>(&observations), 1);
    }
  });
}

int RunTrack(const TrackArguments& arguments) {
  const Clock::time_point start = Clock::now();
  std::optional<Settings> settings;
  const std::unique_ptr<Dataset> dataset = arguments.dataset.Open(&settings);
  slam::TrackerOptions tracker_options = slam::TrackerOptions::FromSettings(*settings);
  tracker_options.Check();
  std::optional<RunEvaluationOptions> evaluation_options;
  if (!arguments.no_eval) evaluation_options = EvaluationArguments{}.Options(settings);
  const std::filesystem::path out_dir = arguments.out_dir;
  PrepareOutputFolder(out_dir);
  const std::size_t frames =
      arguments.max_frames > 0 ? std::min(arguments.max_frames, dataset->size()) : dataset->size();

  slam::Map map;
  std::vector<slam::FrameTrackingStats> frame_stats;
  slam::LocalMappingStats mapping_stats;
  std::size_t tracked = 0;
  std::size_t keyframes_made = 0;
  auto progress = [&](const slam::FrameTrackingStats& stats, std::size_t done) {
    tracked += stats.state == slam::TrackingState::kOk ? 1 : 0;
    keyframes_made += stats.keyframe ? 1 : 0;
    PrintProgress("track", done, frames,
                  fmt::format("{}  keyframes {}  features {}  matches {}  {:.1f} ms",
                              slam::TrackingStateName(stats.state), keyframes_made, stats.features,
                              stats.matches, stats.extraction_ms + stats.tracking_ms));
  };
  std::unique_ptr<slam::Tracker> tracker;
  if (arguments.sequential) {
    slam::LocalMapper mapper(slam::LocalMapperOptions{}, &map);
    slam::InlineLocalMapping sink(&mapper);
    tracker = std::make_unique<slam::Tracker>(tracker_options, dataset->camera(), &map, &sink);
    for (std::size_t index = 0; index < frames; ++index) {
      frame_stats.push_back(tracker->Track(dataset->Load(index)));
      progress(frame_stats.back(), index + 1);
    }
    mapping_stats = mapper.stats();
  } else {
    slam::LocalMappingThread mapping(
        std::make_unique<slam::LocalMapper>(slam::LocalMapperOptions{}, &map));
    tracker = std::make_unique<slam::Tracker>(tracker_options, dataset->camera(), &map, &mapping);
    std::size_t done = 0;
    slam::TrackingThread tracking(
        tracker.get(), [&](const slam::FrameTrackingStats& stats) { progress(stats, ++done); });
    for (std::size_t index = 0; index < frames; ++index) tracking.AddFrame(dataset->Load(index));
    frame_stats = tracking.Finish();
    mapping.Stop();
    mapping_stats = mapping.stats();
  }

  if (arguments.final_ba_iterations > 0) {
    slam::BundleAdjustmentOptions options;
    options.first_iterations = arguments.final_ba_iterations;
    options.second_iterations = arguments.final_ba_iterations;
    const slam::GlobalBundleAdjustmentResult result = slam::GlobalBundleAdjustment(&map, options);
    fmt::print(stderr,
               "track: final bundle adjustment over {} keyframes, {} points, {} observations: "
               "cost {:.4g} -> {:.4g}, {} outliers\n",
               result.keyframes, result.points, result.observations, result.solve.initial_cost,
               result.solve.final_cost, result.solve.outliers);
  }
  const Trajectory trajectory = tracker->EstimatedTrajectory();
  Trajectory keyframes;
  std::vector<std::shared_ptr<slam::MapPoint>> points;
  {
    const slam::Map::ReadLock lock = map.LockForReading();
    for (const slam::KeyFrame* keyframe : map.KeyFrames()) {
      keyframes.push_back({keyframe->timestamp, keyframe->T_world_cam()});
    }
    points = map.MapPoints();
  }
  WriteTumTrajectory(out_dir / "trajectory.txt", trajectory);
  WriteTumTrajectory(out_dir / "keyframes.txt", keyframes);
  WritePointCloud(out_dir / "points.ply", points);
  WriteFrameStatistics(out_dir / "tracking_stats.csv", frame_stats);

  std::vector<double> per_frame_ms;
  std::size_t relocalised = 0;
  std::size_t lost = 0;
  for (const slam::FrameTrackingStats& stats : frame_stats) {
    per_frame_ms.push_back(stats.extraction_ms + stats.tracking_ms);
    relocalised += stats.relocalised ? 1 : 0;
    lost += stats.state == slam::TrackingState::kOk ? 0 : 1;
  }
  const double wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  nlohmann::json timing = {{"tracking_ms", per_frame_ms},
                           {"frames", frame_stats.size()},
                           {"wall_seconds", wall_seconds}};
  if (const std::optional<double> peak = PeakResidentMegabytes()) timing["peak_memory_mb"] = *peak;
  WriteFileAtomically(out_dir / "timing.json",
                      [&timing](std::ostream& file) { file << timing.dump(2) << "\n"; });

  RunTiming run_timing;
  run_timing.tracking_ms = per_frame_ms;
  const TimingSummary speed = SummariseTiming(run_timing);
  fmt::print(
      "track: {} frames, {} tracked, {} not tracked, {} relocalised; {} keyframes ({} culled), "
      "{} map points; tracking thread per frame: median {:.1f} ms, mean {:.1f} ms, p95 {:.1f} ms; "
      "local mapping {:.1f} ms per keyframe\n",
      frame_stats.size(), frame_stats.size() - lost, lost, relocalised, keyframes.size(),
      mapping_stats.culled_keyframes, points.size(), speed.tracking_ms_median.value_or(0.0),
      speed.tracking_ms_mean.value_or(0.0), speed.tracking_ms_p95.value_or(0.0),
      mapping_stats.keyframes > 0
          ? mapping_stats.milliseconds / static_cast<double>(mapping_stats.keyframes)
          : 0.0);
  fmt::print(
      "track: wrote trajectory.txt, keyframes.txt, points.ply, tracking_stats.csv and "
      "timing.json to {}\n",
      out_dir.string());
  if (evaluation_options) {
    if (trajectory.empty()) {
      spdlog::warn("no frame was tracked: nothing to evaluate");
    } else {
      EvaluateAndPrint(RunFolder::Read(out_dir), *dataset, *evaluation_options);
    }
  }
  return 0;
}

}  // namespace

Action RegisterTrackCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "track",
      "Track a sequence with the Tracking and LocalMapping threads (ORB features, local bundle "
      "adjustment; no Gaussian mapping): writes the trajectory, keyframes, sparse map and "
      "per-frame statistics, and the ATE where ground truth exists");
  auto arguments = std::make_shared<TrackArguments>();
  arguments->dataset.AddTo(*command);
  command->add_option("--out", arguments->out_dir, "Output run folder")->required();
  command->add_option("--max-frames", arguments->max_frames, "Track only the first N frames");
  command->add_flag("--sequential", arguments->sequential,
                    "Run local mapping on the tracking thread after each keyframe "
                    "(deterministic; slower)");
  command
      ->add_option("--final-ba", arguments->final_ba_iterations,
                   "Iterations of the bundle adjustment over the whole map after the last "
                   "frame (each of its two passes; 0 = none)")
      ->capture_default_str();
  command->add_flag("--no-eval", arguments->no_eval, "Skip the evaluation (metrics.json)");
  return [arguments] { return RunTrack(*arguments); };
}

}  // namespace rgbds::app

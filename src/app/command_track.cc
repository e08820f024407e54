// `rgbds_slam track`: the Tracking, LocalMapping and LoopClosing threads on a sequence (no Gaussian
// mapping),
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
#include "rgbds/features/vocabulary.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/slam/global_bundle_adjustment.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/loop_closer.h"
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
  bool no_loop_closing = false;
  int odometry_horizon = 0;
  double drift_degrees = 0.0;
  bool no_local_ba = false;
  std::string vocabulary;  // empty: the embedded default
};

int RunTrack(const TrackArguments& arguments) {
  const Clock::time_point start = Clock::now();
  std::optional<Settings> settings;
  const std::unique_ptr<Dataset> dataset = arguments.dataset.Open(&settings);
  // Without --config: the settings' defaults (the dataset gave the camera).
  slam::TrackerOptions tracker_options =
      slam::TrackerOptions::FromSettings(settings.value_or(Settings{}));
  tracker_options.odometry_horizon_keyframes = arguments.odometry_horizon;
  tracker_options.drift_degrees_per_keyframe = arguments.drift_degrees;
  tracker_options.Check();
  std::optional<RunEvaluationOptions> evaluation_options;
  if (!arguments.no_eval) evaluation_options = EvaluationArguments{}.Options(settings);
  const features::Vocabulary* vocabulary = &features::DefaultVocabulary();
  features::Vocabulary loaded_vocabulary;
  if (!arguments.vocabulary.empty()) {
    loaded_vocabulary = features::Vocabulary::Load(arguments.vocabulary);
    vocabulary = &loaded_vocabulary;
  }
  // Created once every input is read and checked: a bad one leaves the folder as it was.
  const std::filesystem::path out_dir = arguments.out_dir;
  const std::filesystem::path renders_dir = PrepareOutputFolder(out_dir);
  const std::size_t frames =
      arguments.max_frames > 0 ? std::min(arguments.max_frames, dataset->size()) : dataset->size();
  slam::LocalMapperOptions mapper_options;
  mapper_options.bundle_adjustment = !arguments.no_local_ba;
  mapper_options.horizon_keyframes = arguments.odometry_horizon;
  slam::LoopClosingOptions loop_options;
  loop_options.background_global_bundle_adjustment = !arguments.sequential;

  slam::Map map;
  std::vector<slam::FrameTrackingStats> frame_stats;
  std::optional<slam::LoopClosingStats> loop_stats;
  slam::LocalMappingStats mapping_stats;
  std::size_t tracked = 0;
  std::size_t keyframes_made = 0;
  ProgressMeter meter("track", frames);
  auto progress = [&](const slam::FrameTrackingStats& stats, std::size_t done) {
    tracked += stats.state == slam::TrackingState::kOk ? 1 : 0;
    keyframes_made += stats.keyframe ? 1 : 0;
    meter.Update(done,
                 fmt::format("{}  keyframes {}  features {}  matches {}  {:.1f} ms",
                             slam::TrackingStateName(stats.state), keyframes_made, stats.features,
                             stats.matches, stats.extraction_ms + stats.tracking_ms));
  };
  std::unique_ptr<slam::Tracker> tracker;
  if (arguments.sequential) {
    slam::LocalMapper mapper(mapper_options, &map);
    std::unique_ptr<slam::LoopCloser> closer;
    if (!arguments.no_loop_closing) {
      closer = std::make_unique<slam::LoopCloser>(loop_options, &map, nullptr);
    }
    slam::InlineLocalMapping sink(&mapper, closer.get());
    tracker = std::make_unique<slam::Tracker>(tracker_options, dataset->camera(), &map, &sink,
                                              vocabulary);
    for (std::size_t index = 0; index < frames; ++index) {
      frame_stats.push_back(tracker->Track(dataset->Load(index)));
      progress(frame_stats.back(), index + 1);
    }
    mapping_stats = mapper.stats();
    if (closer != nullptr) loop_stats = closer->stats();
  } else {
    // LocalMapping hands each mapped keyframe to LoopClosing, which pauses LocalMapping while it
    // corrects the map.
    std::unique_ptr<slam::LoopClosingThread> loop_thread;
    slam::LocalMappingThread mapping(std::make_unique<slam::LocalMapper>(mapper_options, &map), 8,
                                     [&loop_thread](slam::KeyFrame* keyframe) {
                                       if (loop_thread != nullptr)
                                         loop_thread->InsertKeyFrame(keyframe);
                                     });
    std::unique_ptr<slam::LoopCloser> closer;
    if (!arguments.no_loop_closing) {
      closer = std::make_unique<slam::LoopCloser>(loop_options, &map, &mapping);
      loop_thread = std::make_unique<slam::LoopClosingThread>(closer.get());
    }
    const slam::StopMappingThreads stop_in_order(&mapping, &loop_thread);
    tracker = std::make_unique<slam::Tracker>(tracker_options, dataset->camera(), &map, &mapping,
                                              vocabulary);
    std::size_t done = 0;
    slam::TrackingThread tracking(
        tracker.get(), [&](const slam::FrameTrackingStats& stats) { progress(stats, ++done); });
    for (std::size_t index = 0; index < frames; ++index) tracking.AddFrame(dataset->Load(index));
    frame_stats = tracking.Finish();
    mapping.Flush();
    if (loop_thread != nullptr) loop_thread->Stop();
    mapping.Stop();
    mapping_stats = mapping.stats();
    if (closer != nullptr) loop_stats = closer->stats();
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
  RemoveEarlierRenders(renders_dir);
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
  RunTiming run_timing;
  run_timing.tracking_ms = per_frame_ms;
  const TimingSummary speed = SummariseTiming(run_timing);
  if (loop_stats) {
    timing["loop_closing"] =
        LoopReport(*loop_stats, frame_stats, speed.tracking_ms_median.value_or(0.0));
  }
  WriteFileAtomically(out_dir / "timing.json",
                      [&timing](std::ostream& file) { file << timing.dump(2) << "\n"; });

  fmt::print(
      "track: {} frames, {} tracked, {} not tracked, {} relocalised; {} keyframes ({} culled), "
      "{} map points; tracking thread per frame: median {:.1f} ms, mean {:.1f} ms, p95 {:.1f} ms; "
      "local mapping {:.1f} ms per keyframe, local BA after {} of them ({} aborted)\n",
      frame_stats.size(), frame_stats.size() - lost, lost, relocalised, keyframes.size(),
      mapping_stats.culled_keyframes, points.size(), speed.tracking_ms_median.value_or(0.0),
      speed.tracking_ms_mean.value_or(0.0), speed.tracking_ms_p95.value_or(0.0),
      mapping_stats.keyframes > 0
          ? mapping_stats.milliseconds / static_cast<double>(mapping_stats.keyframes)
          : 0.0,
      mapping_stats.bundle_adjustments, mapping_stats.aborted_bundle_adjustments);
  if (loop_stats) {
    fmt::print(
        "track: loop closing: {} loops closed; {} database queries ({:.2f} ms each), {} "
        "consistent candidates, {} rejected by geometry; vocabulary {} words\n",
        loop_stats->loops.size(), loop_stats->queries,
        loop_stats->queries > 0 ? loop_stats->query_ms / loop_stats->queries : 0.0,
        loop_stats->consistent_candidates, loop_stats->rejected_geometry, vocabulary->WordCount());
  }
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
      "Track a sequence with the Tracking, LocalMapping and LoopClosing threads (ORB features, "
      "local bundle adjustment, bag-of-words loop closure; no Gaussian mapping): writes the "
      "trajectory, keyframes, sparse map and "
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
  command->add_flag("--no-loop-closing", arguments->no_loop_closing,
                    "Run without the LoopClosing thread (odometry with a local map only)");
  command->add_option("--vocabulary", arguments->vocabulary,
                      "Bag-of-words vocabulary for relocalisation and loop detection: this "
                      "project's binary format or ORB-SLAM's ORBvoc.txt (default: the embedded "
                      "vocabulary, trained on the project's own synthetic images)");
  command->add_flag("--no-eval", arguments->no_eval, "Skip the evaluation (metrics.json)");
  command
      ->add_option("--odometry-horizon", arguments->odometry_horizon,
                   "Test hook: track against the newest N keyframes only, so that tracking "
                   "drifts like odometry until a loop closes (0 = off)")
      ->check(CLI::NonNegativeNumber);
  command->add_flag("--no-local-ba", arguments->no_local_ba,
                    "Test hook: local mapping without bundle adjustment");
  command->add_option("--drift", arguments->drift_degrees,
                      "Test hook: turn each new keyframe by this many degrees (a deliberate "
                      "heading drift for loop-closing tests; 0 = off)");
  return [arguments] { return RunTrack(*arguments); };
}

}  // namespace rgbds::app

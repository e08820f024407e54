// `rgbds_slam run`: the full system (Tracking, LocalMapping, LoopClosing and GaussianMapping) on a
// sequence, writing the run folder of ARCHITECTURE.md and, where ground truth exists, its
// evaluation.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "rgbds/app/map_store.h"
#include "rgbds/app/system.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/clock.h"
#include "rgbds/core/error.h"
#include "rgbds/eval/run_evaluation.h"
#include "rgbds/eval/timing_summary.h"
#include "rgbds/eval/trajectory_alignment.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds::app {
namespace {

using Clock = SteadyClock;

struct RunArguments {
  DatasetArguments dataset;
  std::string out_dir;
  std::size_t max_frames = 0;
  bool no_semantic = false;
  bool depth_exr = false;
  bool semantic_ply = false;
  bool realtime = false;
  std::uint64_t seed = 1;
  std::string device = "auto";
  int threads = 0;
  bool sequential = false;
  bool no_loop_closing = false;
  bool no_gaussian = false;
  std::string vocabulary;
  std::string load_map;
  int final_ba_iterations = 20;
  int iterations_per_keyframe = -1;
  int final_iterations = -1;
  int mapping_nice = 10;
  int max_keyframe_lag = -1;  // -1: Gaussian.maxKeyframeLag
  std::size_t render_every = 1;
  bool no_eval = false;
};

// SIGINT / SIGTERM: the first one stops reading frames (everything read is still tracked,
// mapped and written); the handler then steps aside, so a second one ends the process at once.
volatile std::sig_atomic_t g_stop_signal = 0;

extern "C" void OnStopSignal(int signal) {
  g_stop_signal = signal;
  std::signal(signal, SIG_DFL);
}

class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    previous_int_ = std::signal(SIGINT, OnStopSignal);
    previous_term_ = std::signal(SIGTERM, OnStopSignal);
  }
  ~StopSignals() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  static bool Stopped() { return g_stop_signal != 0; }
  static const char* Name() { return g_stop_signal == SIGTERM ? "SIGTERM" : "SIGINT"; }
  static int Number() { return g_stop_signal == SIGTERM ? SIGTERM : SIGINT; }

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

// run.log: every log message of the run (warnings included) plus a status line every tenth of
// the sequence and the summary, next to the outputs. Removed from the logger at the end.
class RunLog {
 public:
  explicit RunLog(const std::filesystem::path& path)
      : sink_(std::make_shared<spdlog::sinks::basic_file_sink_mt>(path.string(), true)) {
    sink_->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~RunLog() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;

  // A line in run.log only (the terminal has the live progress line).
  void Write(const std::string& line) {
    spdlog::details::log_msg message("rgbds", spdlog::level::info, line);
    sink_->log(message);
    sink_->flush();
  }

 private:
  std::shared_ptr<spdlog::sinks::basic_file_sink_mt> sink_;
};

// The mapping figures over time, for timing.json and the report.
struct TimelineSample {
  double seconds = 0.0;
  std::size_t frames = 0;
  std::size_t keyframes = 0;
  std::size_t gaussians = 0;
  long long iterations = 0;
};

// The progress line: frame, state, keyframes, map points, Gaussians, tracking FPS, mapping it/s
// (over the last sample interval); after the last frame, the keyframes still queued for
// GaussianMapping, then the final refinement's iterations. run.log gets a line per tenth of the
// sequence and one every 10 s after it.
class RunProgress {
 public:
  RunProgress(std::size_t frames, int final_iterations, Clock::time_point start, RunLog* log)
      : frames_(frames), final_iterations_(final_iterations), start_(start), log_(log) {}

  void Update(const SystemStatus& status, bool finishing, bool force_sample = false) {
    const double now = SecondsSince(start_);
    if (force_sample || timeline_.empty() || now - timeline_.back().seconds >= 1.0) {
      TimelineSample sample;
      sample.seconds = now;
      sample.frames = status.frames_tracked;
      sample.keyframes = status.gaussian.keyframes;
      sample.gaussians = status.gaussian.gaussians;
      sample.iterations = status.gaussian.iterations;
      if (!timeline_.empty()) {
        const TimelineSample& last = timeline_.back();
        if (sample.seconds > last.seconds) {
          iterations_per_second_ = static_cast<double>(sample.iterations - last.iterations) /
                                   (sample.seconds - last.seconds);
        }
      }
      timeline_.push_back(sample);
    }
    const std::string mapping = fmt::format(
        "keyframes {}  points {}  Gaussians {}  mapping {:.1f} it/s{}", status.keyframes,
        status.map_points, status.gaussian.gaussians, iterations_per_second_,
        status.loops > 0 ? fmt::format("  loops {}", status.loops) : std::string());
    std::string line;
    if (!finishing) {
      if (tracking_start_ < 0.0) tracking_start_ = now;
      const double fps = now > tracking_start_
                             ? static_cast<double>(status.frames_tracked) / (now - tracking_start_)
                             : 0.0;
      const std::string details =
          fmt::format("{}  {:.1f} FPS  {}", slam::TrackingStateName(status.state), fps, mapping);
      const std::size_t done = std::min(status.frames_tracked, frames_);
      if (!tracking_progress_) tracking_progress_.emplace("run", frames_);
      tracking_progress_->Update(done, details);
      line = fmt::format("run: frame {}/{}  {}", status.frames_tracked, frames_, details);
      const std::size_t tenth = frames_ > 0 ? (status.frames_tracked * 10) / frames_ : 10;
      if (tenth == last_logged_tenth_) line.clear();
      last_logged_tenth_ = tenth;
    } else if (status.gaussian.keyframes < status.gaussian_keyframes_sent) {
      const std::string label = "map keyframes";
      if (!keyframe_progress_) {
        keyframe_progress_.emplace(label, status.gaussian_keyframes_sent, "keyframe");
      }
      keyframe_progress_->Update(status.gaussian.keyframes, mapping);
      line = fmt::format("{} {}/{}  {}", label, status.gaussian.keyframes,
                         status.gaussian_keyframes_sent, mapping);
    } else {
      if (refine_base_ < 0) refine_base_ = status.gaussian.iterations;
      const auto done = static_cast<std::size_t>(
          std::min<long long>(status.gaussian.iterations - refine_base_, final_iterations_));
      if (!refine_progress_) {
        refine_progress_.emplace("refine", static_cast<std::size_t>(final_iterations_),
                                 "iteration");
      }
      refine_progress_->Update(done, mapping);
      line = fmt::format("refine: iteration {}/{}  {}", done, final_iterations_, mapping);
    }
    if (finishing && !force_sample && now - last_logged_seconds_ < 10.0) line.clear();
    if (!line.empty()) {
      last_logged_seconds_ = now;
      log_->Write(fmt::format("{}  iterations {}", line, status.gaussian.iterations));
    }
  }

  const std::vector<TimelineSample>& timeline() const { return timeline_; }

 private:
  std::size_t frames_;
  int final_iterations_;
  Clock::time_point start_;
  RunLog* log_;
  std::vector<TimelineSample> timeline_;
  double iterations_per_second_ = 0.0;
  double tracking_start_ = -1.0;
  long long refine_base_ = -1;
  double last_logged_seconds_ = 0.0;
  std::optional<ProgressMeter> tracking_progress_, keyframe_progress_, refine_progress_;
  std::size_t last_logged_tenth_ = std::numeric_limits<std::size_t>::max();
};

// Mapping figures of one phase of the run (during the stream, after it): the iterations and
// keyframes between two snapshots of the mapper's counters, over `seconds` of wall time.
nlohmann::json MappingPhase(const GaussianMapperStats& end, const GaussianMapperStats& begin,
                            double seconds) {
  const long long iterations = end.iterations - begin.iterations;
  return {
      {"iterations", iterations},
      {"keyframes", end.keyframes - begin.keyframes},
      {"wall_seconds", seconds},
      {"iterations_per_second", seconds > 0.0 ? static_cast<double>(iterations) / seconds : 0.0}};
}

// The seconds from each keyframe's creation to its seeding: summary and the list.
nlohmann::json SeedingDelayJson(std::vector<double> delays) {
  nlohmann::json json = {{"keyframes", delays.size()}, {"each", delays}};
  if (delays.empty()) return json;
  std::sort(delays.begin(), delays.end());
  json["median"] = delays[delays.size() / 2];
  json["max"] = delays.back();
  return json;
}

nlohmann::json TimelineJson(const std::vector<TimelineSample>& timeline) {
  nlohmann::json samples = nlohmann::json::array();
  for (const TimelineSample& sample : timeline) {
    samples.push_back({{"seconds", sample.seconds},
                       {"frames", sample.frames},
                       {"keyframes", sample.keyframes},
                       {"gaussians", sample.gaussians},
                       {"iterations", sample.iterations}});
  }
  return samples;
}

// Sequence frame index of each trajectory entry (matched by timestamp among the frames read).
std::vector<std::pair<std::size_t, Pose>> TrackedFramePoses(const Trajectory& trajectory,
                                                            const Dataset& dataset,
                                                            std::size_t frames_read) {
  std::map<double, std::size_t> index_of;
  for (std::size_t index = 0; index < frames_read; ++index) {
    index_of[dataset.timestamp(index)] = index;
  }
  std::vector<std::pair<std::size_t, Pose>> poses;
  for (const StampedPose& pose : trajectory) {
    const auto found = index_of.find(pose.timestamp);
    if (found != index_of.end()) poses.emplace_back(found->second, pose.T_world_cam);
  }
  return poses;
}

// After an error in the middle of a run (a frame that cannot be read, a thread's error): the
// frames tracked so far, the keyframes and the sparse points go to OUT/partial/ with a
// status.json naming the error, so that a night's work is not lost; the run's usual files in
// OUT (an earlier run's, perhaps) are left as they are. The Gaussian map is not saved: the
// error may have come from it. Never throws (the caller is reporting the error).
void SavePartialRun(const std::filesystem::path& out_dir, System* system, const std::string& error,
                    std::size_t frames_read, std::size_t frames_in_sequence) {
  const std::filesystem::path partial = out_dir / "partial";
  try {
    system->Abandon();
    const Trajectory trajectory = system->EstimatedTrajectory();
    const Trajectory keyframes = system->KeyFrameTrajectory();
    std::vector<std::shared_ptr<slam::MapPoint>> points;
    {
      const slam::Map::ReadLock lock = system->map().LockForReading();
      points = system->map().MapPoints();
    }
    std::filesystem::create_directories(partial);
    WriteTumTrajectory(partial / "trajectory.txt", trajectory);
    WriteTumTrajectory(partial / "keyframes.txt", keyframes);
    WritePointCloud(partial / "points.ply", points);
    const nlohmann::json status = {{"failed", true},
                                   {"error", error},
                                   {"frames_read", frames_read},
                                   {"frames_in_sequence", frames_in_sequence},
                                   {"frames_in_trajectory", trajectory.size()},
                                   {"keyframes", keyframes.size()},
                                   {"map_points", points.size()}};
    WriteFileAtomically(partial / "status.json",
                        [&status](std::ostream& file) { file << status.dump(2) << "\n"; });
    fmt::print(stderr,
               "run: stopped by the error below after {} of {} frames; the {} frames tracked, "
               "{} keyframes and {} points are in {}\n",
               frames_read, frames_in_sequence, trajectory.size(), keyframes.size(), points.size(),
               partial.string());
  } catch (const std::exception& nested) {
    fmt::print(stderr, "run: could not save what was tracked to {}: {}\n", partial.string(),
               nested.what());
  }
}

int RunRun(const RunArguments& arguments) {
  const Clock::time_point start = Clock::now();
  const ComputeDevice device = ResolveDeviceArgument(arguments.device);

  // Everything is read and checked before any work starts.
  std::optional<Settings> settings;
  const std::unique_ptr<Dataset> dataset = arguments.dataset.Open(&settings);
  const Settings effective = settings.value_or(Settings{});
  SystemOptions options = SystemOptions::FromSettings(effective);
  options.sequential = arguments.sequential;
  options.loop_closing = !arguments.no_loop_closing;
  options.gaussian_mapping = !arguments.no_gaussian;
  options.final_bundle_iterations = arguments.final_ba_iterations;
  options.mapping_nice = arguments.mapping_nice;
  if (arguments.max_keyframe_lag >= 0) {
    options.gaussian_max_lag = static_cast<std::size_t>(arguments.max_keyframe_lag);
  }
  if (arguments.realtime) {
    // A live camera does not wait for the mapper: it takes each keyframe in as it comes and
    // trains between keyframes on what tracking leaves.
    options.gaussian_max_lag = 0;
    options.gaussian_live_pacing = true;
  }
  options.gaussian.seed = arguments.seed;
  options.gaussian.threads = arguments.threads;
  options.gaussian.device = device;
  if (arguments.iterations_per_keyframe >= 0) {
    options.iterations_per_keyframe = arguments.iterations_per_keyframe;
  }
  if (arguments.final_iterations >= 0) options.final_iterations = arguments.final_iterations;
  if (arguments.no_semantic) {
    options.gaussian.loss.use_semantic = false;
  } else if (options.gaussian.loss.use_semantic && !dataset->has_semantics()) {
    spdlog::warn("dataset {} has no semantic images; mapping without the semantic loss",
                 dataset->root().string());
    options.gaussian.loss.use_semantic = false;
  }
  options.Check();
  std::optional<RunEvaluationOptions> evaluation_options;
  if (!arguments.no_eval) evaluation_options = EvaluationArguments{}.Options(settings);
  const features::Vocabulary* vocabulary = &features::DefaultVocabulary();
  features::Vocabulary loaded_vocabulary;
  if (!arguments.vocabulary.empty()) {
    loaded_vocabulary = features::Vocabulary::Load(arguments.vocabulary);
    vocabulary = &loaded_vocabulary;
  }
  // A map to continue (loaded before the output folder is touched: a bad map leaves it as it
  // was): the tracker relocalises in it; its Gaussian keyframes get their images
  // from the dataset the map was made from (this one, or the one its source.json names).
  std::unique_ptr<slam::Map> loaded_map;
  std::unique_ptr<GaussianMapper> loaded_gaussian;
  // The other dataset a continued map was made from, and the loader of its frames when the
  // Gaussian map's keyframe images may be released and reloaded (System::SetFrameLoaders).
  std::unique_ptr<Dataset> other_source;
  FrameLoader map_frames;
  if (!arguments.load_map.empty()) {
    auto source_dataset = [&](const MapSource& source) -> const Dataset* {
      if (std::filesystem::weakly_canonical(source.dataset) ==
          std::filesystem::weakly_canonical(dataset->root())) {
        return dataset.get();
      }
      if (other_source == nullptr) {
        DatasetOpenOptions open;
        open.settings = &effective;
        open.layout = ParseLayout(source.layout);
        other_source = OpenDataset(source.dataset, open);
      }
      return other_source.get();
    };
    auto load_frame = [&](const MapSource& source, std::size_t frame_index) {
      const Dataset* from = source_dataset(source);
      RGBDS_CHECK(frame_index < from->size(),
                  "map {}: a keyframe is frame {} of {}, which has {} frames", arguments.load_map,
                  frame_index, from->root().string(), from->size());
      return from->Load(frame_index);
    };
    LoadedSystemMap loaded =
        LoadSystemMap(arguments.load_map, vocabulary, dataset->camera(),
                      options.gaussian_mapping ? &options.gaussian : nullptr, load_frame);
    loaded_map = std::move(loaded.map);
    loaded_gaussian = std::move(loaded.gaussian);
    if (loaded_gaussian != nullptr) {
      // Opened here, once: the loader runs on the GaussianMapping thread.
      const Dataset* from = source_dataset(*loaded.source);
      map_frames = [from](std::size_t frame_index) { return from->Load(frame_index); };
    }
    fmt::print(stderr, "run: continuing map {} ({} keyframes, {} map points{})\n",
               arguments.load_map, loaded.sparse.keyframes, loaded.sparse.map_points,
               loaded_gaussian != nullptr
                   ? fmt::format(", {} Gaussians", loaded_gaussian->model().size())
                   : std::string());
  }
  // From the moment the run folder exists, SIGINT / SIGTERM end the run with a consistent folder
  // (before, with nothing written, they end the process at once).
  const StopSignals signals;
  const std::filesystem::path out_dir = arguments.out_dir;
  const std::filesystem::path renders_dir = PrepareOutputFolder(out_dir);
  const std::size_t frames =
      arguments.max_frames > 0 ? std::min(arguments.max_frames, dataset->size()) : dataset->size();

  RunLog log(out_dir / "run.log");
  spdlog::info("run: {} frames of {} ({}), {} mode, Gaussian mapping {}, loop closing {}", frames,
               dataset->root().string(), LayoutName(dataset->layout()),
               arguments.sequential ? "sequential" : "threaded",
               options.gaussian_mapping ? "on" : "off", options.loop_closing ? "on" : "off");

  System system(options, dataset->camera(), vocabulary, std::move(loaded_map),
                std::move(loaded_gaussian));
  // Keyframe images beyond Gaussian.keyframeImageCacheMB are released and reloaded from disk.
  const Dataset* run_dataset = dataset.get();
  system.SetFrameLoaders(
      [run_dataset](std::size_t frame_index) { return run_dataset->Load(frame_index); },
      std::move(map_frames));
  // Ctrl-C during a wait for GaussianMapping stops reading at once, not when the mapper caught up.
  system.SetWaitInterrupt([] { return StopSignals::Stopped(); });
  RunProgress progress(frames, options.gaussian_mapping ? options.final_iterations : 0, start,
                       &log);

  // Feed the frames: as fast as the tracker takes them, or at the camera's rate (--realtime),
  // dropping a frame that arrives while the tracker is still two frames behind, like a live
  // camera would.
  std::size_t frames_read = 0;
  std::size_t frames_dropped = 0;
  const double first_timestamp = frames > 0 ? dataset->timestamp(0) : 0.0;
  const Clock::time_point feed_start = Clock::now();
  SystemResult result;
  SystemStatus stream_end;  // at the last frame read
  std::optional<GaussianMapSnapshot> snapshot;
  double feeding_seconds = 0.0;
  double finishing_seconds = 0.0;  // System::Finish: queued keyframes, final BA, refinement
  bool interrupted = false;
  try {
    for (std::size_t index = 0; index < frames && !StopSignals::Stopped(); ++index) {
      if (arguments.realtime) {
        const auto due =
            feed_start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                             dataset->timestamp(index) - first_timestamp));
        std::this_thread::sleep_until(due);
        if (system.QueuedFrames() >= 2) {
          ++frames_dropped;
          frames_read = index + 1;
          continue;
        }
      }
      system.AddFrame(dataset->Load(index));
      frames_read = index + 1;
      progress.Update(system.status(), /*finishing=*/false);
    }
    interrupted = StopSignals::Stopped();
    if (interrupted) {
      spdlog::warn(
          "{}: stopped reading at frame {} of {}; tracking, mapping and writing what was "
          "read (a second signal ends the process at once)",
          StopSignals::Name(), frames_read, frames);
    }
    feeding_seconds = SecondsSince(feed_start);
    stream_end = system.status();
    if (arguments.realtime && system.has_gaussian_map() && evaluation_options) {
      // The map as it stands when the last frame arrives (before the keyframes still queued and
      // the final refinement), evaluated after the run.
      snapshot.emplace();
      system.WithGaussianMap([&snapshot](GaussianMapper& map) {
        snapshot->model = map.model();
        snapshot->stats = map.stats();
      });
      snapshot->seconds = SecondsSince(start);
    }
    fmt::print(stderr,
               "run: last frame read; finishing mapping and loop closing, then {} "
               "refinement iterations\n",
               options.gaussian_mapping ? options.final_iterations : 0);
    const Clock::time_point finish_start = Clock::now();
    result = system.Finish(
        [&progress](const SystemStatus& status) { progress.Update(status, /*finishing=*/true); });
    finishing_seconds = SecondsSince(finish_start);
  } catch (const std::exception& error) {
    SavePartialRun(out_dir, &system, error.what(), frames_read, frames);
    throw;
  }
  progress.Update(system.status(), /*finishing=*/true, /*force_sample=*/true);

  // Outputs.
  RemoveEarlierRenders(renders_dir);
  const Trajectory trajectory = system.EstimatedTrajectory();
  const Trajectory keyframes = system.KeyFrameTrajectory();
  std::vector<std::shared_ptr<slam::MapPoint>> points;
  {
    const slam::Map::ReadLock lock = system.map().LockForReading();
    points = system.map().MapPoints();
  }
  WriteTumTrajectory(out_dir / "trajectory.txt", trajectory);
  WriteTumTrajectory(out_dir / "keyframes.txt", keyframes);
  WritePointCloud(out_dir / "points.ply", points);
  WriteFrameStatistics(out_dir / "tracking_stats.csv", result.frames);
  std::size_t rendered = 0;
  nlohmann::json stream_end_map;  // --realtime: the snapshot's report
  if (system.has_gaussian_map()) {
    const std::vector<std::pair<std::size_t, Pose>> poses =
        TrackedFramePoses(trajectory, *dataset, frames_read);
    const std::vector<std::pair<std::uint32_t, std::size_t>> keyframe_frames =
        system.GaussianKeyframeFrames();
    system.WithGaussianMap([&](GaussianMapper& map) {
      map.Export(out_dir, arguments.semantic_ply);
      std::size_t to_render = 0;
      for (const auto& [index, pose] : poses) to_render += index % arguments.render_every == 0;
      RenderOutput output;
      ProgressMeter render_progress("render", to_render);
      for (const auto& [index, T_world_cam] : poses) {
        if (index % arguments.render_every != 0) continue;
        map.Render(dataset->camera(), T_world_cam, &output);
        // Shown with the exposure of the keyframe nearest in time (never fitted to this frame).
        map.ApplyNearestExposure(keyframe_frames, index, &output);
        WriteRenderedFrame(renders_dir, index, output, effective.rgbd.depth_map_factor,
                           RenderedFiles{arguments.depth_exr, options.gaussian.loss.use_semantic});
        render_progress.Update(++rendered);
      }
    });
    if (snapshot) {
      stream_end_map = SnapshotReport(*snapshot, options.gaussian, dataset->camera(), *dataset,
                                      poses, /*every=*/5);
      if (stream_end_map.contains("psnr_db")) {
        fmt::print(
            "run: the map at the end of the stream ({} keyframes, {} Gaussians, {} "
            "iterations): PSNR {:.2f} dB over {} frames (every-5)\n",
            snapshot->stats.keyframes, snapshot->model.size(), snapshot->stats.iterations,
            stream_end_map["psnr_db"].get<double>(),
            stream_end_map["psnr_frames"].get<std::size_t>());
      }
    }
  }

  MapSource source;
  source.dataset = std::filesystem::absolute(dataset->root());
  source.layout = LayoutName(dataset->layout());
  SaveSystemMap(out_dir / "map", &system, vocabulary, source);

  std::vector<double> per_frame_ms;
  std::size_t lost = 0;
  for (const slam::FrameTrackingStats& stats : result.frames) {
    per_frame_ms.push_back(stats.extraction_ms + stats.tracking_ms);
    lost += stats.state == slam::TrackingState::kOk ? 0 : 1;
  }
  RunTiming run_timing;
  run_timing.tracking_ms = per_frame_ms;
  const TimingSummary speed = SummariseTiming(run_timing);
  const double wall_seconds = SecondsSince(start);
  // Frames over the feeding time, less the waits for GaussianMapping (the tracker's own pace).
  const double tracking_seconds = feeding_seconds - stream_end.mapping_wait_seconds;
  const double tracking_fps_wall =
      tracking_seconds > 0.0 ? static_cast<double>(result.frames.size()) / tracking_seconds : 0.0;
  nlohmann::json timing = {
      {"tracking_ms", per_frame_ms},
      {"frames", result.frames.size()},
      {"wall_seconds", wall_seconds},
      {"feeding_seconds", feeding_seconds},
      {"tracking_fps_wall", tracking_fps_wall},
      {"mapping_iterations", result.gaussian.iterations},
      {"mapping_seconds", result.gaussian.training_seconds},
      {"keyframes_mapped", result.gaussian.keyframes},
      {"keyframe_image_reloads", result.gaussian.keyframe_image_reloads},
      {"final_refinement_seconds", result.final_refinement_seconds},
      {"mapping_wait_seconds", stream_end.mapping_wait_seconds},
      {"mapping_during_stream", MappingPhase(stream_end.gaussian, {}, feeding_seconds)},
      {"mapping_after_stream",
       MappingPhase(result.gaussian, stream_end.gaussian, finishing_seconds)},
      {"keyframe_seeding_delay_s", SeedingDelayJson(system.KeyframeSeedingDelays())},
      {"map_at_stream_end", stream_end_map},
      {"mapping_timeline", TimelineJson(progress.timeline())},
      {"interrupted", interrupted},
      {"frames_read", frames_read},
      {"frames_dropped", frames_dropped},
      {"realtime", arguments.realtime},
      {"device", DeviceDescription(device)},
      {"exposure", ExposureModeName(options.gaussian.exposure.mode)}};
  const std::optional<double> peak_memory_mb = PeakResidentMegabytes();
  if (peak_memory_mb) timing["peak_memory_mb"] = *peak_memory_mb;
  if (result.loop_closing) {
    timing["loop_closing"] =
        LoopReport(*result.loop_closing, result.frames, speed.tracking_ms_median.value_or(0.0));
  }
  WriteFileAtomically(out_dir / "timing.json",
                      [&timing](std::ostream& file) { file << timing.dump(2) << "\n"; });

  const std::string summary = fmt::format(
      "run: {} frames read{}, {} tracked, {} not tracked; {} keyframes, {} map points, {} loops; "
      "{} Gaussians after {} iterations ({:.1f} it/s over {:.1f} s of mapping; {} of them during "
      "the stream{}); tracking median {:.1f} ms per frame, {:.1f} FPS over the sequence; wall "
      "{:.1f} s{}",
      frames_read,
      frames_dropped > 0 ? fmt::format(" ({} dropped by --realtime)", frames_dropped) : "",
      result.frames.size() - lost, lost, keyframes.size(), points.size(),
      result.loop_closing ? result.loop_closing->loops.size() : 0, result.gaussian.gaussians,
      result.gaussian.iterations,
      result.gaussian.training_seconds > 0.0
          ? static_cast<double>(result.gaussian.iterations) / result.gaussian.training_seconds
          : 0.0,
      result.gaussian.training_seconds, stream_end.gaussian.iterations,
      stream_end.mapping_wait_seconds > 0.0
          ? fmt::format(", which waited {:.1f} s for mapping", stream_end.mapping_wait_seconds)
          : std::string(),
      speed.tracking_ms_median.value_or(0.0), tracking_fps_wall, wall_seconds,
      peak_memory_mb ? fmt::format(", peak RSS {:.0f} MB", *peak_memory_mb) : std::string());
  fmt::print("{}\n", summary);
  log.Write(summary);
  fmt::print(
      "run: wrote trajectory.txt, keyframes.txt, points.ply, {}map/, {} renders, "
      "timing.json, tracking_stats.csv and run.log to {} ({:.0f} MB)\n",
      !system.has_gaussian_map() ? ""
      : options.gaussian.loss.use_semantic && arguments.semantic_ply
          ? "gaussians.ply, gaussians_semantic.ply, "
          : "gaussians.ply, ",
      rendered, out_dir.string(), static_cast<double>(FolderBytes(out_dir)) / 1e6);

  if (evaluation_options) {
    const nlohmann::json status = {{"interrupted", interrupted},
                                   {"frames_read", frames_read},
                                   {"frames_in_sequence", frames},
                                   {"frames_dropped", frames_dropped},
                                   {"frames_tracked", result.frames.size() - lost},
                                   {"device", DeviceDescription(device)}};
    // The trajectory alignment needs 3 poses (1 without alignment): a run that tracked fewer (one
    // stopped early, a sequence that never starts a map) is not evaluated, and its metrics.json
    // says why, next to the run's status.
    const std::size_t poses_needed =
        evaluation_options->trajectory.alignment == AlignmentKind::kNone ? 1 : 3;
    if (dataset->ReferenceTrajectory().empty()) {
      spdlog::warn(
          "dataset {} has no ground-truth poses: run not evaluated (no metrics.json, "
          "no report.html)",
          dataset->root().string());
    } else if (trajectory.size() < poses_needed) {
      const std::string reason =
          fmt::format("{} frames in the trajectory, the {} alignment needs {}", trajectory.size(),
                      AlignmentName(evaluation_options->trajectory.alignment), poses_needed);
      spdlog::warn("run not evaluated: {} (metrics.json has the run's status only)", reason);
      WriteMetricsJson(out_dir / "metrics.json",
                       {{"run", status}, {"evaluated", false}, {"not_evaluated", reason}});
    } else {
      EvaluateAndPrint(RunFolder::Read(out_dir), *dataset, *evaluation_options, {{"run", status}});
    }
  }
  if (interrupted) {
    fmt::print(stderr, "run: interrupted by {}; the run folder holds the {} frames read\n",
               StopSignals::Name(), frames_read);
    return 128 + StopSignals::Number();  // the shell's status for a process ended by the signal
  }
  return 0;
}

}  // namespace

Action RegisterRunCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "run",
      "The full system: Tracking, LocalMapping, LoopClosing and GaussianMapping over one map "
      "database; writes the trajectory, keyframes, sparse and Gaussian maps, renders, timing "
      "and, where ground truth exists, metrics.json");
  auto arguments = std::make_shared<RunArguments>();
  arguments->dataset.AddTo(*command);
  command
      ->add_option("--out", arguments->out_dir,
                   "Run folder (created if missing; a previous run's outputs in it are replaced)")
      ->required();
  command->add_option("--max-frames", arguments->max_frames, "Run on the first N frames (0 = all)")
      ->capture_default_str();
  command->add_flag("--no-semantic", arguments->no_semantic, "Map without the semantic loss");
  AddOptionalOutputFlags(*command, &arguments->semantic_ply, &arguments->depth_exr);
  command->add_flag("--realtime", arguments->realtime,
                    "Feed frames at the camera's rate (their timestamps), dropping those that "
                    "arrive while tracking is behind; reports what tracking and mapping kept up "
                    "with");
  command->add_option("--seed", arguments->seed, "Gaussian mapper seed (keyframe sampling, splits)")
      ->capture_default_str();
  AddDeviceOption(*command, &arguments->device);
  command
      ->add_option("--threads", arguments->threads,
                   "OpenMP threads of the Gaussian mapper (0 = all cores)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  command
      ->add_option("--max-keyframe-lag", arguments->max_keyframe_lag,
                   "Wait before the next frame while more keyframes than this have not been "
                   "taken in by Gaussian mapping (default: Gaussian.maxKeyframeLag; 0 = never "
                   "wait; --realtime never waits)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  command
      ->add_option("--mapping-nice", arguments->mapping_nice,
                   "Nice steps of the Gaussian mapping threads: they train on the CPU tracking "
                   "leaves (0 = same priority)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  command->add_flag("--sequential", arguments->sequential,
                    "Every stage on one thread, in order, with a fixed iteration budget per "
                    "keyframe: deterministic for a seed and thread count (slower)");
  command->add_flag("--no-loop-closing", arguments->no_loop_closing,
                    "Run without the LoopClosing thread");
  command->add_flag("--no-gaussian", arguments->no_gaussian,
                    "Run without GaussianMapping (the SLAM threads only, as `track`)");
  command->add_option("--vocabulary", arguments->vocabulary,
                      "Bag-of-words vocabulary (default: the embedded one)");
  command->add_option("--load-map", arguments->load_map,
                      "A map/ folder of an earlier run to relocalise in and continue");
  command
      ->add_option("--final-ba", arguments->final_ba_iterations,
                   "Iterations of the bundle adjustment over the whole map after the last "
                   "frame (each of its two passes; 0 = none)")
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
  command
      ->add_option("--render-every", arguments->render_every,
                   "Render the tracked frames whose index is a multiple of N")
      ->check(CLI::Range(std::size_t{1}, std::numeric_limits<std::size_t>::max()))
      ->capture_default_str();
  command->add_flag("--no-eval", arguments->no_eval, "Skip the evaluation (metrics.json)");
  return [arguments] { return RunRun(*arguments); };
}

}  // namespace rgbds::app

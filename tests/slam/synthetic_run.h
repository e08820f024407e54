#pragma once

// End-to-end runs of the tracker on the project's synthetic sequence, shared by the sequential
// (tracker_test.cc) and threaded (slam_threads_test.cc) tests.

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "rgbds/core/error.h"
#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"
#include "rgbds/eval/trajectory_evaluation.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/io/dataset.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/loop_closer.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/slam_threads.h"
#include "rgbds/slam/tracker.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds::slam::test_support {

// The loop's frame count: frame i lies at phase i / kLoopFrames. 150 frames (half the default
// 300) move the camera up to 6.6 cm and 3.8 degrees per frame, still handheld-like, at half the
// rendering cost (about 3 to 5 s at 320 x 240 on the 2-core build machine).
constexpr int kLoopFrames = 150;
// Frames of the loop the accuracy tests track (a bit over half of it).
constexpr std::size_t kTrackedFrames = 80;

// Renders the default scene and camera loop at 320 x 240 once per test executable: ctest runs
// every test in a process of its own and rendering costs seconds, so the frames are kept next to
// the executable (EXE.sequence/), stamped with the executable's modification time (a relink, e.g.
// after a change to the renderer, renders again) and written under an exclusive file lock
// (ctest -j runs processes side by side). Returns the folder.
inline std::filesystem::path RenderedSequence() {
  const std::filesystem::path executable = std::filesystem::read_symlink("/proc/self/exe");
  const std::filesystem::path folder = executable.string() + ".sequence";
  const std::string stamp =
      fmt::format("{} {}", std::filesystem::last_write_time(executable).time_since_epoch().count(),
                  kLoopFrames);
  const std::string lock_path = executable.string() + ".sequence.lock";
  const int lock = ::open(lock_path.c_str(), O_CREAT | O_RDWR, 0644);
  RGBDS_CHECK(lock >= 0 && ::flock(lock, LOCK_EX) == 0, "cannot lock {}", lock_path);
  struct Unlock {
    int fd;
    ~Unlock() {
      ::flock(fd, LOCK_UN);
      ::close(fd);
    }
  } unlock{lock};
  const std::filesystem::path stamp_path = folder / "rendered_by.txt";
  std::string existing;
  if (std::ifstream in(stamp_path); in) std::getline(in, existing);
  if (existing == stamp) return folder;
  std::filesystem::remove_all(folder);
  SyntheticOptions options;
  options.width = 320;
  options.height = 240;
  options.frames = kLoopFrames;
#if defined(__SANITIZE_THREAD__)
  // ThreadSanitizer does not see OpenMP's (uninstrumented) synchronisation: render on this
  // thread only, so that no false report comes from the renderer.
  options.threads = 1;
#endif
  GenerateSyntheticSequence(folder, options);
  std::ofstream(stamp_path) << stamp << "\n";
  return folder;
}

// The rendered sequence, read back with the ordinary dataset reader and the settings file the
// generator writes.
class SyntheticSequence {
 public:
  SyntheticSequence() {
    const std::filesystem::path folder = RenderedSequence();
    settings_ = LoadSettings(folder / "settings.yaml");
    DatasetOpenOptions open;
    open.settings = &settings_;
    dataset_ = OpenDataset(folder, open);
    reference_ = dataset_->ReferenceTrajectory();
  }
  SyntheticSequence(const SyntheticSequence&) = delete;
  SyntheticSequence& operator=(const SyntheticSequence&) = delete;

  const Settings& settings() const { return settings_; }
  const PinholeCamera& camera() const { return dataset_->camera(); }
  std::size_t size() const { return dataset_->size(); }
  FrameData Frame(std::size_t index) const { return dataset_->Load(index); }
  // Frames [first, last).
  std::vector<FrameData> Frames(std::size_t first, std::size_t last) const {
    std::vector<FrameData> frames;
    for (std::size_t i = first; i < last; ++i) frames.push_back(Frame(i));
    return frames;
  }
  // Ground truth (timestamp, T_world_cam) of every frame.
  const Trajectory& reference() const { return reference_; }
  // The ground truth of the given frames, with their (possibly relabelled) timestamps.
  Trajectory ReferenceOf(const std::vector<FrameData>& frames) const {
    Trajectory reference;
    for (const FrameData& frame : frames) {
      reference.push_back({frame.timestamp, reference_.at(frame.index).T_world_cam});
    }
    return reference;
  }

 private:
  Settings settings_;
  std::unique_ptr<Dataset> dataset_;
  Trajectory reference_;
};

// The sequence's settings, except the keypoints needed to start a map: ORB-SLAM's 500 is meant
// for 640 x 480, where the extractor finds its 1000 features; at 320 x 240 it finds about 510
// (the upper pyramid levels are tiny), so 500 would leave no margin.
inline TrackerOptions TestTrackerOptions(const Settings& settings) {
  TrackerOptions options = TrackerOptions::FromSettings(settings);
  options.min_initial_points = 300;
  return options;
}

// A frame with its images replaced: black colour and/or no depth (a covered lens, a sensor that
// returns nothing).
inline FrameData Blanked(const FrameData& frame, bool black_rgb, bool no_depth) {
  FrameData blanked = frame;
  blanked.rgb = black_rgb ? cv::Mat::zeros(frame.rgb.size(), frame.rgb.type()) : frame.rgb.clone();
  blanked.depth =
      no_depth ? cv::Mat::zeros(frame.depth.size(), frame.depth.type()) : frame.depth.clone();
  return blanked;
}

// Loop closing for a run: the vocabulary the tracker uses (keyframe bags of words, database
// relocalisation) and, when `loop_closing`, a LoopCloser after local mapping.
struct LoopSetup {
  const features::Vocabulary* vocabulary = &features::DefaultVocabulary();
  bool loop_closing = true;
  LoopClosingOptions options;
  LocalMapperOptions local_mapping;  // also used without loop closing
};

struct RunResult {
  std::vector<FrameTrackingStats> stats;
  std::optional<LoopClosingStats> loops;  // with loop closing
  Trajectory trajectory;
  std::size_t keyframes = 0;   // good keyframes in the map at the end
  std::size_t map_points = 0;  // good points
  LocalMappingStats mapping;
  // The largest RigidTransformError of a keyframe pose at the end (round-off: ~1e-15).
  double keyframe_pose_error = 0.0;
};

inline void SummariseMap(const Map& map, RunResult* result) {
  const Map::ReadLock lock = map.LockForReading();
  result->keyframes = map.KeyFrameCount();
  result->map_points = map.MapPointCount();
  for (const KeyFrame* keyframe : map.KeyFrames()) {
    result->keyframe_pose_error = std::max(
        result->keyframe_pose_error, RigidTransformError(map.KeyFramePose(keyframe).matrix()));
  }
}

// Sequential mode: local mapping inline after each keyframe (deterministic).
// With `loop`, the loop closer runs inline after local mapping, its global BA in the foreground.
inline RunResult RunSequential(const TrackerOptions& options, const PinholeCamera& camera,
                               const std::vector<FrameData>& frames,
                               const LoopSetup* loop = nullptr) {
  Map map;
  LocalMapper mapper(loop != nullptr ? loop->local_mapping : LocalMapperOptions{}, &map);
  std::unique_ptr<LoopCloser> closer;
  if (loop != nullptr && loop->loop_closing) {
    LoopClosingOptions loop_options = loop->options;
    loop_options.background_global_bundle_adjustment = false;
    closer = std::make_unique<LoopCloser>(loop_options, &map, nullptr);
  }
  InlineLocalMapping sink(&mapper, closer.get());
  Tracker tracker(options, camera, &map, &sink, loop != nullptr ? loop->vocabulary : nullptr);
  RunResult result;
  for (const FrameData& frame : frames) result.stats.push_back(tracker.Track(frame));
  result.trajectory = tracker.EstimatedTrajectory();
  result.mapping = mapper.stats();
  if (closer != nullptr) result.loops = closer->stats();
  SummariseMap(map, &result);
  return result;
}

// Threaded mode: the Tracking and LocalMapping threads, as `rgbds_slam track` runs them.
// With `loop`, the LoopClosing thread too (global BA in the background).
inline RunResult RunThreaded(const TrackerOptions& options, const PinholeCamera& camera,
                             const std::vector<FrameData>& frames,
                             const LoopSetup* loop = nullptr) {
  Map map;
  RunResult result;
  std::unique_ptr<LoopClosingThread> loop_thread;
  LocalMappingThread mapping(
      std::make_unique<LocalMapper>(loop != nullptr ? loop->local_mapping : LocalMapperOptions{},
                                    &map),
      8, [&loop_thread](KeyFrame* keyframe) {
        if (loop_thread != nullptr) loop_thread->InsertKeyFrame(keyframe);
      });
  std::unique_ptr<LoopCloser> closer;
  if (loop != nullptr && loop->loop_closing) {
    closer = std::make_unique<LoopCloser>(loop->options, &map, &mapping);
    loop_thread = std::make_unique<LoopClosingThread>(closer.get());
  }
  const StopMappingThreads stop_in_order(&mapping, &loop_thread);
  Tracker tracker(options, camera, &map, &mapping, loop != nullptr ? loop->vocabulary : nullptr);
  {
    TrackingThread tracking(&tracker, {});
    for (const FrameData& frame : frames) tracking.AddFrame(frame);
    result.stats = tracking.Finish();
  }
  mapping.Flush();
  if (loop_thread != nullptr) loop_thread->Stop();
  if (closer != nullptr) result.loops = closer->stats();
  mapping.Stop();
  result.mapping = mapping.stats();
  result.trajectory = tracker.EstimatedTrajectory();
  SummariseMap(map, &result);
  return result;
}

inline std::size_t CountState(const RunResult& result, TrackingState state) {
  std::size_t count = 0;
  for (const FrameTrackingStats& stats : result.stats) count += stats.state == state ? 1 : 0;
  return count;
}

// ATE RMSE (metres) after SE(3) alignment, as `rgbds_slam eval` reports it.
inline double AteRmse(const Trajectory& estimate, const Trajectory& reference) {
  return EvaluateTrajectory(estimate, reference).ate.translation.rmse;
}

// The loop-closing tests' premise and claim, on the drift hook's runs with and without loop
// closing: without it the hook must really have drifted (an ATE over 3 cm; else the run with it
// proves nothing about the correction), and loop closing must at least halve the ATE.
inline void ExpectLoopClosingHalvesTheDrift(double ate_closed, double ate_open) {
  EXPECT_GT(ate_open, 0.03) << "the drift hook did not drift";
  EXPECT_LE(ate_closed, 0.5 * ate_open);
}

}  // namespace rgbds::slam::test_support

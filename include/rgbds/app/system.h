#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/core/settings.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/gaussian_mapping_thread.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/slam/global_bundle_adjustment.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/loop_closer.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"
#include "rgbds/slam/slam_threads.h"
#include "rgbds/slam/tracker.h"

namespace rgbds::app {

struct SystemOptions {
  slam::TrackerOptions tracker;
  slam::LocalMapperOptions local_mapping;
  bool loop_closing = true;
  slam::LoopClosingOptions loop;
  // GaussianMapping (off: the SLAM threads only, as `track` runs them).
  bool gaussian_mapping = true;
  GaussianMapperOptions gaussian;
  // Optimiser steps after each keyframe, and over all keyframes after the last frame.
  int iterations_per_keyframe = 50;
  int final_iterations = 1000;
  // Threaded mode: the mapper keeps training between keyframes (on idle CPU: it runs at a lower
  // priority than tracking). Its iteration count then depends on the machine's speed.
  bool train_when_idle = true;
  // Nice steps of the GaussianMapping thread and its OpenMP team: on a machine with few cores
  // the tracker keeps its pace while the mapper trains on what is left.
  int mapping_nice = 10;
  // Keyframes waiting for GaussianMapping before local mapping blocks on it.
  std::size_t gaussian_queue_capacity = 64;
  // Threaded mode, the mapper's pace (Gaussian.maxKeyframeLag): AddFrame() waits while more than
  // this many keyframes have not been taken in by GaussianMapping (queued for local mapping or for
  // it, or in their per-keyframe iterations), so that the map keeps up with the stream as a live
  // system's must, instead of leaving its work until after the last frame. 0 = never wait.
  std::size_t gaussian_max_lag = 2;
  // Threaded mode, the live case (`run --realtime`): a new keyframe ends the current one's
  // per-keyframe iterations, so every keyframe is seeded as soon as it is made
  // (GaussianMappingThreadOptions::new_keyframe_ends_budget); the stream is not slowed.
  bool gaussian_live_pacing = false;
  // Everything on the caller's thread, in order (local mapping, loop closing with a foreground
  // global BA, Gaussian mapping with its per-keyframe budget): deterministic for a seed.
  bool sequential = false;
  // Bundle adjustment over the whole map after the last frame (iterations of each of its two
  // passes; 0 = none). Its corrections reach the Gaussian map before the final refinement.
  int final_bundle_iterations = 20;

  // The options of `settings` (tracking, mapping, Gaussian keys).
  static SystemOptions FromSettings(const Settings& settings);
  void Check() const;  // throws rgbds::Error naming the field out of range
};

// A snapshot for progress lines (cheap; from any thread).
struct SystemStatus {
  std::size_t frames_added = 0;
  std::size_t frames_tracked = 0;  // processed by the tracker, lost ones included
  std::size_t frames_lost = 0;
  slam::TrackingState state = slam::TrackingState::kNotInitialised;
  std::size_t keyframes = 0;  // good keyframes of the map
  std::size_t map_points = 0;
  std::size_t loops = 0;
  GaussianMapperStats gaussian;             // of the Gaussian map (zero without GaussianMapping)
  std::size_t gaussian_keyframes_sent = 0;  // keyframes handed to it in this run
  // Wall time AddFrame() spent waiting for GaussianMapping (SystemOptions::gaussian_max_lag).
  double mapping_wait_seconds = 0.0;
};

// The images of frame `frame_index` of a sequence (Dataset::Load).
using FrameLoader = std::function<FrameData(std::size_t frame_index)>;

// Everything `Finish()` measured.
struct SystemResult {
  std::vector<slam::FrameTrackingStats> frames;  // per tracked frame, in order
  slam::LocalMappingStats local_mapping;
  std::optional<slam::LoopClosingStats> loop_closing;
  std::optional<slam::GlobalBundleAdjustmentResult> final_bundle;
  GaussianMapperStats gaussian;
  double final_refinement_seconds = 0.0;
};

// The full system: Tracking, LocalMapping, LoopClosing and GaussianMapping over one map database
// (ARCHITECTURE.md). Frames go in through AddFrame(); the tracker makes keyframes, local mapping
// maps them and hands each one (pose and images) to GaussianMapping and to loop closing; every
// keyframe correction (local BA, loop, essential graph, global BA) reaches the Gaussian map as a
// pose update, so its Gaussians follow their anchor keyframes.
//
// Threads (unless SystemOptions::sequential): tracking, local mapping, loop closing (with its
// global-BA thread) and Gaussian mapping, which runs at a lower priority. AddFrame() blocks while
// two frames wait for the tracker. Finish() drains every queue in the only safe order and stops
// every thread; the destructor does the same (without the final steps) when an exception
// unwinds, so the system never deadlocks or crashes at exit.
//
// Not copyable; AddFrame() and Finish() from one thread; status() from any thread in threaded
// mode (in sequential mode everything runs on the caller's thread, so from that one).
class System {
 public:
  // `vocabulary` must outlive the system (null: relocalisation by thumbnails, no loop closing).
  // `map` (may be null: a new map) is a map database to continue, e.g. a loaded map/: the
  // tracker relocalises in it, and `gaussian` (may be null) is its Gaussian map, whose keyframes
  // must already be restored.
  System(const SystemOptions& options, const PinholeCamera& camera,
         const features::Vocabulary* vocabulary, std::unique_ptr<slam::Map> map = nullptr,
         std::unique_ptr<GaussianMapper> gaussian = nullptr);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Tracks one frame (queued in threaded mode). Its images are shared, not copied: the caller
  // must not write into them afterwards.
  void AddFrame(const FrameData& frame);
  // A check AddFrame() makes while it waits for GaussianMapping (gaussian_max_lag): when it
  // returns true the wait ends at once (e.g. Ctrl-C asked the run to stop reading frames).
  void SetWaitInterrupt(std::function<bool()> interrupted) {
    wait_interrupted_ = std::move(interrupted);
  }
  // Frames waiting for the tracker (threaded mode; realtime feeding drops a frame instead of
  // waiting when the tracker is behind).
  std::size_t QueuedFrames() const;

  // Tracks every queued frame, maps every keyframe, waits for loop closing, runs the final
  // bundle adjustment and the final Gaussian refinement, and stops every thread. Call once;
  // rethrows the first error of any thread.
  // `on_progress` (may be empty) is called about twice a second during the final refinement.
  SystemResult Finish(const std::function<void(const SystemStatus&)>& on_progress = {});

  // After an error of any thread (or of the caller's, e.g. a frame that cannot be read): tracks
  // the frames already queued (unless tracking is what failed), then stops local mapping and
  // loop closing where they are (queued keyframes are dropped; errors they hit meanwhile are
  // ignored: the caller is reporting one), without the final steps, so that what was tracked
  // can be read and saved. Afterwards only status(),
  // map(), EstimatedTrajectory() and KeyFrameTrajectory() may be called. Never throws.
  void Abandon() noexcept;

  SystemStatus status() const;

  // The map database (its lock guards it while threads run), the trajectory of every tracked
  // frame and the keyframes' (both from the current keyframe poses).
  const slam::Map& map() const { return *map_; }
  slam::Map& map() { return *map_; }
  Trajectory EstimatedTrajectory() const;
  Trajectory KeyFrameTrajectory() const;
  // The Gaussian keyframes made from this run's frames: (keyframe id, frame index) each, for
  // GaussianMapper::NearestKeyframe.
  std::vector<std::pair<std::uint32_t, std::size_t>> GaussianKeyframeFrames() const;
  // Runs `function` on the Gaussian map (between two training iterations while mapping runs).
  // Throws without GaussianMapping.
  bool has_gaussian_map() const;
  // Threaded mode: per Gaussian keyframe of this run seeded so far, the seconds from its creation
  // by the tracker to the end of its seeding into the Gaussian map, in the order of seeding
  // (empty in sequential mode, where seeding is immediate).
  std::vector<double> KeyframeSeedingDelays() const;
  void WithGaussianMap(const std::function<void(GaussianMapper&)>& function);

  // Lets GaussianMapping release the image pyramids of the keyframes it used least recently once
  // they exceed options.gaussian.keyframe_image_cache_bytes, and reload a keyframe's frame when it
  // trains on it again (GaussianMapper::SetKeyframeImageSource): `run_frames` loads the frames
  // given to AddFrame() (by FrameData::index), `map_frames` those of the sequence a continued
  // Gaussian map was made from (by its keyframes' frame_index; may be empty for a new map). Both
  // are called on the GaussianMapping thread, so they must be safe to call there (Dataset::Load
  // is). Without this call no keyframe image is released. Does nothing without GaussianMapping;
  // throws rgbds::Error for an empty `run_frames`, or an empty `map_frames` when the continued
  // map has Gaussian keyframes.
  void SetFrameLoaders(FrameLoader run_frames, FrameLoader map_frames = {});

 private:
  class KeyFrameTap;

  // On the tracking thread: the keyframe's images, taken from the frame being tracked.
  void OnKeyFrame(slam::KeyFrame* keyframe);
  // On the local-mapping thread: the mapped keyframe goes to GaussianMapping and loop closing.
  void OnMapped(slam::KeyFrame* keyframe);
  void ForwardPoseUpdates(const std::vector<slam::KeyFramePoseUpdate>& updates);
  void OnTracked(const slam::FrameTrackingStats& stats);
  // Threaded mode: waits while GaussianMapping lags by more than options_.gaussian_max_lag.
  void WaitForGaussianMapping();
  // What GaussianMapping gets of a frame (the semantic images only with the semantic loss).
  ImagePyramidInput GaussianImagesOf(const FrameData& frame) const;

  SystemOptions options_;
  PinholeCamera camera_;
  const features::Vocabulary* vocabulary_;
  std::unique_ptr<slam::Map> map_;

  // Frames given to the tracker whose tracking has not finished (their images become a
  // keyframe's), and the images of keyframes not yet handed to GaussianMapping.
  mutable std::mutex images_mutex_;
  std::map<std::size_t, FrameData> frames_in_flight_;
  std::map<std::int64_t, ImagePyramidInput> keyframe_images_;
  // When the tracker made each keyframe (for KeyframeSeedingDelays).
  std::map<std::uint32_t, std::chrono::steady_clock::time_point> keyframe_created_;

  // Keyframes GaussianMapping has (pose updates of the others are dropped: their pose is read
  // when they are sent). Guarded by handoff_mutex_, held from reading a keyframe's pose to
  // queuing it, so that a correction made meanwhile is never lost.
  std::mutex handoff_mutex_;
  std::set<std::int64_t> gaussian_keyframes_;

  // The frame each Gaussian keyframe was made from, for reloading its images (SetFrameLoaders):
  // written before a keyframe is handed to GaussianMapping, read on its thread.
  struct KeyframeFrame {
    std::size_t frame_index = 0;
    bool of_continued_map = false;  // a frame of the continued map's sequence, not of this run's
  };
  mutable std::mutex keyframe_frames_mutex_;
  std::map<std::uint32_t, KeyframeFrame> keyframe_frames_;

  std::atomic<std::size_t> frames_added_{0};
  std::atomic<std::size_t> frames_tracked_{0};
  std::atomic<std::size_t> frames_lost_{0};
  std::atomic<int> state_{0};
  std::atomic<std::size_t> gaussian_keyframes_sent_{0};  // in this run (not a loaded map's)
  std::atomic<double> mapping_wait_seconds_{0.0};
  std::function<bool()> wait_interrupted_;  // see SetWaitInterrupt

  // Sequential mode.
  std::unique_ptr<slam::LocalMapper> inline_mapper_;
  std::unique_ptr<GaussianMapper> inline_gaussian_;
  std::vector<slam::FrameTrackingStats> inline_frames_;

  // Threaded mode, declared in construction order (destroyed in reverse).
  std::unique_ptr<GaussianMappingThread> gaussian_thread_;
  std::unique_ptr<slam::LoopClosingThread> loop_thread_;
  std::unique_ptr<slam::LocalMappingThread> mapping_thread_;
  std::unique_ptr<slam::LoopCloser> loop_closer_;
  std::unique_ptr<slam::StopMappingThreads> stop_in_order_;
  std::unique_ptr<KeyFrameTap> tap_;
  std::unique_ptr<slam::Tracker> tracker_;
  std::unique_ptr<slam::TrackingThread> tracking_thread_;
  bool finished_ = false;
};

}  // namespace rgbds::app

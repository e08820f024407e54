#include "rgbds/app/system.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "rgbds/core/error.h"
#include "rgbds/slam/global_bundle_adjustment.h"

namespace rgbds::app {

SystemOptions SystemOptions::FromSettings(const Settings& settings) {
  SystemOptions options;
  options.tracker = slam::TrackerOptions::FromSettings(settings);
  options.gaussian = GaussianMapperOptions::FromSettings(settings.gaussian);
  options.iterations_per_keyframe = settings.gaussian.iterations_per_keyframe;
  options.final_iterations = settings.gaussian.final_iterations;
  options.gaussian_max_lag = static_cast<std::size_t>(settings.gaussian.max_keyframe_lag);
  return options;
}

void SystemOptions::Check() const {
  tracker.Check();
  local_mapping.Check();
  loop.Check();
  gaussian.Check();
  RGBDS_CHECK(iterations_per_keyframe >= 0,
              "SystemOptions.iterations_per_keyframe is {}, expected a non-negative count",
              iterations_per_keyframe);
  RGBDS_CHECK(final_iterations >= 0,
              "SystemOptions.final_iterations is {}, expected a non-negative count",
              final_iterations);
  RGBDS_CHECK(mapping_nice >= 0 && mapping_nice <= 19,
              "SystemOptions.mapping_nice is {}, expected 0 to 19", mapping_nice);
  RGBDS_CHECK(gaussian_queue_capacity >= 1,
              "SystemOptions.gaussian_queue_capacity is {}, expected at least 1",
              gaussian_queue_capacity);
  RGBDS_CHECK(final_bundle_iterations >= 0,
              "SystemOptions.final_bundle_iterations is {}, expected a non-negative count",
              final_bundle_iterations);
}

// The tracker's keyframe sink: takes each new keyframe's images for GaussianMapping, then hands
// the keyframe to local mapping (the thread, or inline in sequential mode).
class System::KeyFrameTap : public slam::KeyFrameSink {
 public:
  KeyFrameTap(System* system, slam::KeyFrameSink* downstream)
      : system_(system), downstream_(downstream) {}

  bool AcceptsKeyFrames() const override {
    return downstream_ == nullptr || downstream_->AcceptsKeyFrames();
  }
  std::size_t QueuedKeyFrames() const override {
    return downstream_ == nullptr ? 0 : downstream_->QueuedKeyFrames();
  }
  void InterruptBundleAdjustment() override {
    if (downstream_ != nullptr) downstream_->InterruptBundleAdjustment();
  }
  void KeyFramesMoved(const std::vector<slam::KeyFramePoseUpdate>& updates) override {
    system_->ForwardPoseUpdates(updates);
  }
  void InsertKeyFrame(slam::KeyFrame* keyframe) override {
    system_->OnKeyFrame(keyframe);
    if (downstream_ != nullptr) {
      downstream_->InsertKeyFrame(keyframe);
    } else {
      system_->inline_mapper_->ProcessKeyFrame(keyframe);
      system_->OnMapped(keyframe);
    }
  }

 private:
  System* system_;
  slam::KeyFrameSink* downstream_;
};

System::System(const SystemOptions& options, const PinholeCamera& camera,
               const features::Vocabulary* vocabulary, std::unique_ptr<slam::Map> map,
               std::unique_ptr<GaussianMapper> gaussian)
    : options_(options),
      camera_(camera),
      vocabulary_(vocabulary),
      map_(map != nullptr ? std::move(map) : std::make_unique<slam::Map>()) {
  options_.Check();
  camera_.Check("system camera");
  // The tap gives GaussianMapping the images; the keyframes of the map database keep none.
  options_.tracker.keep_keyframe_images = false;
  const bool loop_closing =
      options_.loop_closing && vocabulary_ != nullptr && !vocabulary_->empty();
  if (options_.loop_closing && !loop_closing) {
    spdlog::warn("no vocabulary: running without loop closing");
  }
  if (options_.gaussian_mapping && gaussian == nullptr) {
    gaussian = std::make_unique<GaussianMapper>(camera_, options_.gaussian);
  }
  if (gaussian != nullptr) {
    // A continued map: its Gaussian keyframes follow the corrections like new ones.
    slam::Map::WriteLock lock = map_->LockForWriting();
    const std::lock_guard<std::mutex> frames_lock(keyframe_frames_mutex_);
    for (const auto& keyframes : {map_->KeyFrames(), map_->CulledKeyFrames()}) {
      for (slam::KeyFrame* keyframe : keyframes) {
        const auto id = static_cast<std::uint32_t>(keyframe->id);
        if (!gaussian->HasKeyframe(id)) continue;
        map_->FollowPose(keyframe, lock);
        gaussian_keyframes_.insert(keyframe->id);
        keyframe_frames_[id] = {keyframe->frame_index, /*of_continued_map=*/true};
      }
    }
  }
  auto forward = [this](const std::vector<slam::KeyFramePoseUpdate>& updates) {
    ForwardPoseUpdates(updates);
  };

  slam::KeyFrameSink* downstream = nullptr;
  if (options_.sequential) {
    inline_mapper_ = std::make_unique<slam::LocalMapper>(options_.local_mapping, map_.get());
    inline_mapper_->SetPoseUpdateCallback(forward);
    if (loop_closing) {
      slam::LoopClosingOptions loop = options_.loop;
      loop.background_global_bundle_adjustment = false;
      loop_closer_ = std::make_unique<slam::LoopCloser>(loop, map_.get(), nullptr);
      loop_closer_->SetPoseUpdateCallback(forward);
    }
    inline_gaussian_ = std::move(gaussian);
  } else {
    if (gaussian != nullptr) {
      GaussianMappingThreadOptions thread_options;
      thread_options.queue_capacity = options_.gaussian_queue_capacity;
      thread_options.iterations_per_keyframe = options_.iterations_per_keyframe;
      thread_options.train_when_idle = options_.train_when_idle;
      thread_options.nice = options_.mapping_nice;
      thread_options.new_keyframe_ends_budget = options_.gaussian_live_pacing;
      gaussian_thread_ =
          std::make_unique<GaussianMappingThread>(std::move(gaussian), thread_options);
    }
    auto mapper = std::make_unique<slam::LocalMapper>(options_.local_mapping, map_.get());
    mapper->SetPoseUpdateCallback(forward);
    mapping_thread_ = std::make_unique<slam::LocalMappingThread>(
        std::move(mapper), 8, [this](slam::KeyFrame* keyframe) { OnMapped(keyframe); });
    if (loop_closing) {
      loop_closer_ =
          std::make_unique<slam::LoopCloser>(options_.loop, map_.get(), mapping_thread_.get());
      loop_closer_->SetPoseUpdateCallback(forward);
      loop_thread_ = std::make_unique<slam::LoopClosingThread>(loop_closer_.get());
    }
    stop_in_order_ =
        std::make_unique<slam::StopMappingThreads>(mapping_thread_.get(), &loop_thread_);
    downstream = mapping_thread_.get();
  }
  tap_ = std::make_unique<KeyFrameTap>(this, downstream);
  tracker_ = std::make_unique<slam::Tracker>(
      options_.tracker, camera_, map_.get(), tap_.get(),
      loop_closing || vocabulary_ != nullptr ? vocabulary_ : nullptr);
  if (!options_.sequential) {
    tracking_thread_ = std::make_unique<slam::TrackingThread>(
        tracker_.get(), [this](const slam::FrameTrackingStats& stats) { OnTracked(stats); });
  }
}

System::~System() = default;

void System::AddFrame(const FrameData& frame) {
  RGBDS_CHECK(!finished_, "System: frame {} added after Finish(), expected every frame before it",
              frame.index);
  {
    const std::lock_guard<std::mutex> lock(images_mutex_);
    frames_in_flight_[frame.index] = frame;
  }
  if (!options_.sequential) WaitForGaussianMapping();
  ++frames_added_;
  if (options_.sequential) {
    const slam::FrameTrackingStats stats = tracker_->Track(frame);
    inline_frames_.push_back(stats);
    OnTracked(stats);
  } else {
    tracking_thread_->AddFrame(frame);
  }
}

void System::WaitForGaussianMapping() {
  if (gaussian_thread_ == nullptr || options_.gaussian_max_lag == 0) return;
  // Polled: the lag has two owners (local mapping's queue, the Gaussian thread), and a frame
  // waiting a few milliseconds longer than it must costs nothing. Both empty their queues on an
  // error, so this never waits for a stopped thread.
  auto lag = [this] { return tap_->QueuedKeyFrames() + gaussian_thread_->keyframes_behind(); };
  if (lag() <= options_.gaussian_max_lag) return;
  const auto start = std::chrono::steady_clock::now();
  while (lag() > options_.gaussian_max_lag && !(wait_interrupted_ && wait_interrupted_())) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  mapping_wait_seconds_ =
      mapping_wait_seconds_.load() +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<double> System::KeyframeSeedingDelays() const {
  std::vector<double> delays;
  if (gaussian_thread_ == nullptr) return delays;
  const std::vector<GaussianMappingThread::SeedingTime> seeded_at =
      gaussian_thread_->seeding_times();
  const std::lock_guard<std::mutex> lock(images_mutex_);
  for (const auto& [id, seeded] : seeded_at) {
    const auto created = keyframe_created_.find(id);
    if (created == keyframe_created_.end()) continue;
    delays.push_back(std::chrono::duration<double>(seeded - created->second).count());
  }
  return delays;
}

std::size_t System::QueuedFrames() const { return frames_added_.load() - frames_tracked_.load(); }

void System::OnTracked(const slam::FrameTrackingStats& stats) {
  {
    const std::lock_guard<std::mutex> lock(images_mutex_);
    frames_in_flight_.erase(stats.frame_index);
  }
  if (stats.state != slam::TrackingState::kOk) ++frames_lost_;
  if (stats.new_map && frames_tracked_.load() > 0 && has_gaussian_map()) {
    spdlog::warn(
        "frame {}: tracking started a new map; the Gaussian map keeps any keyframes of the "
        "abandoned one",
        stats.frame_index);
  }
  state_ = static_cast<int>(stats.state);
  ++frames_tracked_;
}

void System::OnKeyFrame(slam::KeyFrame* keyframe) {
  if (inline_gaussian_ == nullptr && gaussian_thread_ == nullptr) return;
  const std::lock_guard<std::mutex> lock(images_mutex_);
  const auto frame = frames_in_flight_.find(keyframe->frame_index);
  RGBDS_CHECK(frame != frames_in_flight_.end(),
              "System: keyframe {} of frame {} has no images (the frame is not being tracked)",
              keyframe->id, keyframe->frame_index);
  keyframe_images_[keyframe->id] = GaussianImagesOf(frame->second);
  keyframe_created_[static_cast<std::uint32_t>(keyframe->id)] = std::chrono::steady_clock::now();
}

ImagePyramidInput System::GaussianImagesOf(const FrameData& frame) const {
  ImagePyramidInput images;
  images.rgb = frame.rgb;
  images.depth = frame.depth;
  if (options_.gaussian.loss.use_semantic) {
    images.semantic_rgb = frame.semantic_rgb;
    images.semantic_ids = frame.semantic_ids;
  }
  return images;
}

void System::OnMapped(slam::KeyFrame* keyframe) {
  if (inline_gaussian_ != nullptr || gaussian_thread_ != nullptr) {
    ImagePyramidInput images;
    bool found = false;
    {
      const std::lock_guard<std::mutex> lock(images_mutex_);
      const auto entry = keyframe_images_.find(keyframe->id);
      if (entry != keyframe_images_.end()) {
        images = std::move(entry->second);
        keyframe_images_.erase(entry);
        found = true;
      }
    }
    if (found) {
      // The pose is read and the keyframe queued under handoff_mutex_: a correction reported
      // meanwhile waits for it and is then forwarded.
      const std::lock_guard<std::mutex> handoff(handoff_mutex_);
      bool bad = false;
      Pose T_world_cam;
      {
        slam::Map::WriteLock lock = map_->LockForWriting();
        bad = keyframe->bad;
        T_world_cam = map_->KeyFramePose(keyframe).inverse();
        // Its Gaussians follow its pose, also once it is culled.
        if (!bad) map_->FollowPose(keyframe, lock);
      }
      if (!bad) {
        const auto id = static_cast<std::uint32_t>(keyframe->id);
        {
          const std::lock_guard<std::mutex> frames_lock(keyframe_frames_mutex_);
          keyframe_frames_[id] = {keyframe->frame_index, /*of_continued_map=*/false};
        }
        if (gaussian_thread_ != nullptr) {
          gaussian_thread_->AddKeyframe(id, T_world_cam, images);
        } else {
          inline_gaussian_->AddKeyframe(id, T_world_cam, images);
          inline_gaussian_->Train(options_.iterations_per_keyframe);
        }
        gaussian_keyframes_.insert(keyframe->id);
        ++gaussian_keyframes_sent_;
      }
    }
  }
  if (loop_thread_ != nullptr) {
    loop_thread_->InsertKeyFrame(keyframe);
  } else if (loop_closer_ != nullptr) {
    loop_closer_->ProcessKeyFrame(keyframe);
  }
}

void System::ForwardPoseUpdates(const std::vector<slam::KeyFramePoseUpdate>& updates) {
  if (inline_gaussian_ == nullptr && gaussian_thread_ == nullptr) return;
  const std::lock_guard<std::mutex> handoff(handoff_mutex_);
  for (const slam::KeyFramePoseUpdate& update : updates) {
    if (gaussian_keyframes_.count(update.keyframe_id) == 0) continue;
    const auto id = static_cast<std::uint32_t>(update.keyframe_id);
    if (gaussian_thread_ != nullptr) {
      gaussian_thread_->UpdateKeyframePose(id, update.T_world_cam);
    } else {
      inline_gaussian_->UpdateKeyframePose(id, update.T_world_cam);
    }
  }
}

SystemResult System::Finish(const std::function<void(const SystemStatus&)>& on_progress) {
  RGBDS_CHECK(!finished_, "System::Finish() called twice, expected once");
  finished_ = true;
  SystemResult result;
  if (options_.sequential) {
    result.frames = inline_frames_;
    result.local_mapping = inline_mapper_->stats();
  } else {
    result.frames = tracking_thread_->Finish();
    mapping_thread_->Flush();
    if (loop_thread_ != nullptr) loop_thread_->Stop();
    mapping_thread_->Stop();
    result.local_mapping = mapping_thread_->stats();
  }
  if (loop_closer_ != nullptr) result.loop_closing = loop_closer_->stats();

  bool has_keyframes = false;
  {
    const slam::Map::ReadLock lock = map_->LockForReading();
    has_keyframes = map_->KeyFrameCount() > 1;
  }
  if (options_.final_bundle_iterations > 0 && has_keyframes) {
    slam::BundleAdjustmentOptions bundle;
    bundle.first_iterations = options_.final_bundle_iterations;
    bundle.second_iterations = options_.final_bundle_iterations;
    result.final_bundle = slam::GlobalBundleAdjustment(map_.get(), bundle);
    ForwardPoseUpdates(result.final_bundle->updates);
  }

  const auto refinement_start = std::chrono::steady_clock::now();
  if (gaussian_thread_ != nullptr) {
    // The refinement runs on the mapping thread; this one reports its progress.
    std::future<void> done = std::async(
        std::launch::async, [this] { gaussian_thread_->Finish(options_.final_iterations); });
    while (done.wait_for(std::chrono::milliseconds(500)) != std::future_status::ready) {
      if (on_progress) on_progress(status());
    }
    done.get();
    result.gaussian = gaussian_thread_->stats();
  } else if (inline_gaussian_ != nullptr) {
    constexpr int kChunk = 50;
    for (int done = 0; done < options_.final_iterations; done += kChunk) {
      inline_gaussian_->Train(std::min(kChunk, options_.final_iterations - done));
      if (on_progress) on_progress(status());
    }
    result.gaussian = inline_gaussian_->stats();
  }
  result.final_refinement_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - refinement_start).count();
  if (on_progress) on_progress(status());
  return result;
}

void System::Abandon() noexcept {
  finished_ = true;
  // The tracker tracks the (at most two) frames still queued, unless it is what failed; then
  // destroying the threads stops them: the tracker first (it feeds local mapping), then local
  // mapping and loop closing in their safe order (StopMappingThreads). The Gaussian thread is
  // left: it only trains, and the trajectory and the sparse map do not need it.
  if (tracking_thread_ != nullptr) {
    try {
      tracking_thread_->Finish();
    } catch (...) {  // the tracker's own error, already being reported
    }
  }
  tracking_thread_.reset();
  stop_in_order_.reset();
}

SystemStatus System::status() const {
  SystemStatus status;
  status.frames_added = frames_added_.load();
  status.frames_tracked = frames_tracked_.load();
  status.frames_lost = frames_lost_.load();
  status.state = static_cast<slam::TrackingState>(state_.load());
  {
    const slam::Map::ReadLock lock = map_->LockForReading();
    status.keyframes = map_->KeyFrameCount();
    status.map_points = map_->MapPointCount();
  }
  status.gaussian_keyframes_sent = gaussian_keyframes_sent_.load();
  status.mapping_wait_seconds = mapping_wait_seconds_.load();
  if (loop_closer_ != nullptr) status.loops = loop_closer_->stats().loops.size();
  if (gaussian_thread_ != nullptr) {
    status.gaussian = gaussian_thread_->stats();
  } else if (inline_gaussian_ != nullptr) {
    status.gaussian = inline_gaussian_->stats();
  }
  return status;
}

Trajectory System::EstimatedTrajectory() const { return tracker_->EstimatedTrajectory(); }

Trajectory System::KeyFrameTrajectory() const {
  Trajectory keyframes;
  const slam::Map::ReadLock lock = map_->LockForReading();
  for (const slam::KeyFrame* keyframe : map_->KeyFrames()) {
    keyframes.push_back({keyframe->timestamp, keyframe->T_world_cam()});
  }
  return keyframes;
}

bool System::has_gaussian_map() const {
  return gaussian_thread_ != nullptr || inline_gaussian_ != nullptr;
}

std::vector<std::pair<std::uint32_t, std::size_t>> System::GaussianKeyframeFrames() const {
  const std::lock_guard<std::mutex> lock(keyframe_frames_mutex_);
  std::vector<std::pair<std::uint32_t, std::size_t>> frames;
  for (const auto& [id, origin] : keyframe_frames_) {
    if (!origin.of_continued_map) frames.emplace_back(id, origin.frame_index);
  }
  return frames;
}

void System::SetFrameLoaders(FrameLoader run_frames, FrameLoader map_frames) {
  if (!has_gaussian_map()) return;
  RGBDS_CHECK(run_frames != nullptr,
              "System::SetFrameLoaders: no loader of this run's frames, expected one");
  {
    const std::lock_guard<std::mutex> lock(keyframe_frames_mutex_);
    const auto continued =
        std::count_if(keyframe_frames_.begin(), keyframe_frames_.end(),
                      [](const auto& entry) { return entry.second.of_continued_map; });
    RGBDS_CHECK(map_frames != nullptr || continued == 0,
                "System::SetFrameLoaders: the continued Gaussian map has {} keyframes and no "
                "loader of its sequence's frames, expected one",
                continued);
  }
  KeyframeImageSource source = [this, run_frames = std::move(run_frames),
                                map_frames = std::move(map_frames)](std::uint32_t id) {
    KeyframeFrame origin;
    {
      const std::lock_guard<std::mutex> lock(keyframe_frames_mutex_);
      const auto found = keyframe_frames_.find(id);
      RGBDS_CHECK(found != keyframe_frames_.end(),
                  "System: Gaussian keyframe {} was made from no frame this system knows", id);
      origin = found->second;
    }
    const FrameLoader& load = origin.of_continued_map ? map_frames : run_frames;
    return GaussianImagesOf(load(origin.frame_index));
  };
  WithGaussianMap(
      [&source](GaussianMapper& mapper) { mapper.SetKeyframeImageSource(std::move(source)); });
}

void System::WithGaussianMap(const std::function<void(GaussianMapper&)>& function) {
  RGBDS_CHECK(has_gaussian_map(), "System: no Gaussian map (GaussianMapping is off)");
  if (gaussian_thread_ != nullptr) {
    gaussian_thread_->WithMapper(function);
  } else {
    function(*inline_gaussian_);
  }
}

}  // namespace rgbds::app

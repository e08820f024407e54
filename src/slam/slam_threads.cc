#include "rgbds/slam/slam_threads.h"

#include <utility>

#include "rgbds/core/error.h"

namespace rgbds::slam {

LocalMappingThread::LocalMappingThread(std::unique_ptr<LocalMapper> mapper, std::size_t capacity,
                                       KeyFrameCallback on_mapped)
    : mapper_(std::move(mapper)), capacity_(capacity), on_mapped_(std::move(on_mapped)) {
  RGBDS_CHECK(mapper_ != nullptr, "LocalMappingThread needs a mapper");
  RGBDS_CHECK(capacity_ > 0, "LocalMappingThread capacity is 0, expected > 0");
  worker_ = std::thread([this] { Run(); });
}

LocalMappingThread::~LocalMappingThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void LocalMappingThread::RethrowError() const {
  if (error_) std::rethrow_exception(error_);
}

bool LocalMappingThread::AcceptsKeyFrames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.empty() && !busy_;
}

std::size_t LocalMappingThread::QueuedKeyFrames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

void LocalMappingThread::InterruptBundleAdjustment() { abort_bundle_ = true; }

void LocalMappingThread::InsertKeyFrame(KeyFrame* keyframe) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return error_ || stopping_ || queue_.size() < capacity_; });
  RethrowError();
  RGBDS_CHECK(!stopping_, "keyframe {} inserted after the local mapping thread stopped",
              keyframe->id);
  queue_.push_back(keyframe);
  lock.unlock();
  changed_.notify_all();
}

void LocalMappingThread::Pause() {
  std::unique_lock<std::mutex> lock(mutex_);
  ++pauses_;
  abort_bundle_ = true;
  changed_.wait(lock, [&] { return !busy_ || error_ || !worker_.joinable(); });
}

void LocalMappingThread::Resume() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    RGBDS_CHECK(pauses_ > 0, "local mapping resumed without a pause");
    --pauses_;
  }
  changed_.notify_all();
}

void LocalMappingThread::Flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return error_ || (queue_.empty() && !busy_) || !worker_.joinable(); });
  RethrowError();
}

void LocalMappingThread::Stop() {
  Flush();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  RethrowError();
}

LocalMappingStats LocalMappingThread::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void LocalMappingThread::Run() {
  while (true) {
    KeyFrame* keyframe = nullptr;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(
          lock, [&] { return (stopping_ && pauses_ == 0) || (!queue_.empty() && pauses_ == 0); });
      if (queue_.empty()) return;  // stopping with nothing left
      keyframe = queue_.front();
      queue_.pop_front();
      busy_ = true;
    }
    changed_.notify_all();
    abort_bundle_ = false;
    try {
      mapper_->ProcessKeyFrame(
          keyframe, [this] { return QueuedKeyFrames() > 0; }, &abort_bundle_);
      if (on_mapped_) on_mapped_(keyframe);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      busy_ = false;
      queue_.clear();
      changed_.notify_all();
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      busy_ = false;
      stats_ = mapper_->stats();
    }
    changed_.notify_all();
  }
}

LoopClosingThread::LoopClosingThread(LoopCloser* loop_closer) : loop_closer_(loop_closer) {
  RGBDS_CHECK(loop_closer_ != nullptr, "LoopClosingThread needs a loop closer");
  worker_ = std::thread([this] { Run(); });
}

LoopClosingThread::~LoopClosingThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void LoopClosingThread::InsertKeyFrame(KeyFrame* keyframe) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_) std::rethrow_exception(error_);
    RGBDS_CHECK(keyframe != nullptr, "null keyframe inserted into the loop closing thread");
    RGBDS_CHECK(!stopping_, "keyframe {} inserted after the loop closing thread stopped",
                keyframe->id);
    queue_.push_back(keyframe);
  }
  changed_.notify_all();
}

void LoopClosingThread::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (error_) std::rethrow_exception(error_);
}

void LoopClosingThread::Run() {
  // Normal priority: the corrections hold the map's write lock (briefly), and a thread of lower
  // priority preempted while holding it would keep tracking waiting (priority inversion). The
  // long background work, the global BA, runs on its own thread at a lower priority.
  try {
    while (true) {
      KeyFrame* keyframe = nullptr;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (queue_.empty()) break;  // stopping with nothing left
        keyframe = queue_.front();
        queue_.pop_front();
      }
      loop_closer_->ProcessKeyFrame(keyframe);
    }
    loop_closer_->WaitForGlobalBundleAdjustment();
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
    queue_.clear();
  }
}

StopMappingThreads::~StopMappingThreads() {
  try {
    mapping_->Stop();
  } catch (...) {  // already reported, or being reported, by the normal path
  }
  if (*loop_closing_ != nullptr) {
    try {
      (*loop_closing_)->Stop();
    } catch (...) {
    }
  }
}

TrackingThread::TrackingThread(Tracker* tracker, FrameCallback on_frame, std::size_t capacity)
    : tracker_(tracker), on_frame_(std::move(on_frame)), capacity_(capacity) {
  RGBDS_CHECK(tracker_ != nullptr, "TrackingThread needs a tracker");
  RGBDS_CHECK(capacity_ > 0, "TrackingThread capacity is 0, expected > 0");
  worker_ = std::thread([this] { Run(); });
}

TrackingThread::~TrackingThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    queue_.clear();
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void TrackingThread::AddFrame(FrameData frame) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return error_ || stopping_ || queue_.size() < capacity_; });
  if (error_) std::rethrow_exception(error_);
  RGBDS_CHECK(!stopping_, "frame {} added after the tracking thread stopped", frame.index);
  queue_.push_back(std::move(frame));
  lock.unlock();
  changed_.notify_all();
}

std::vector<FrameTrackingStats> TrackingThread::Finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (error_) std::rethrow_exception(error_);
  return stats_;
}

void TrackingThread::Run() {
  while (true) {
    FrameData frame;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;
      frame = std::move(queue_.front());
      queue_.pop_front();
    }
    changed_.notify_all();
    try {
      const FrameTrackingStats stats = tracker_->Track(frame);
      if (on_frame_) on_frame_(stats);
      std::lock_guard<std::mutex> lock(mutex_);
      stats_.push_back(stats);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      queue_.clear();
      changed_.notify_all();
      return;
    }
  }
}

}  // namespace rgbds::slam

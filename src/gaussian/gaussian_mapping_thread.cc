#include "rgbds/gaussian/gaussian_mapping_thread.h"

#include <utility>

#include <spdlog/spdlog.h>

#include "rgbds/core/error.h"
#include "rgbds/core/thread_priority.h"

namespace rgbds {

GaussianMappingThread::GaussianMappingThread(std::unique_ptr<GaussianMapper> mapper,
                                             const GaussianMappingThreadOptions& options)
    : mapper_(std::move(mapper)), options_(options) {
  RGBDS_CHECK(mapper_ != nullptr, "GaussianMappingThread: the mapper is null, expected a mapper");
  RGBDS_CHECK(options_.queue_capacity >= 1,
              "GaussianMappingThreadOptions.queue_capacity is {}, expected at least 1",
              options_.queue_capacity);
  RGBDS_CHECK(options_.iterations_per_keyframe >= 0,
              "GaussianMappingThreadOptions.iterations_per_keyframe is {}, expected a "
              "non-negative count",
              options_.iterations_per_keyframe);
  RGBDS_CHECK(options_.nice >= 0 && options_.nice <= 19,
              "GaussianMappingThreadOptions.nice is {}, expected 0 to 19", options_.nice);
  stats_ = mapper_->stats();
  worker_ = std::thread([this] { Run(); });
}

GaussianMappingThread::~GaussianMappingThread() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    queue_.clear();
    queued_keyframes_ = 0;
    in_keyframe_budget_ = false;
  }
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void GaussianMappingThread::RethrowWorkerError() {
  if (worker_error_) std::rethrow_exception(worker_error_);
}

void GaussianMappingThread::AddKeyframe(std::uint32_t id, const Pose& T_world_cam,
                                        const ImagePyramidInput& images) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [this] {
    return worker_error_ || finishing_ || stopping_ || queued_keyframes_ < options_.queue_capacity;
  });
  RethrowWorkerError();
  RGBDS_CHECK(!finishing_ && !stopping_,
              "GaussianMappingThread: keyframe {} added after Finish(), expected every keyframe "
              "before it",
              id);
  Message message;
  message.kind = Message::Kind::kKeyframe;
  message.id = id;
  message.T_world_cam = T_world_cam;
  message.images = images;
  queue_.push_back(std::move(message));
  ++queued_keyframes_;
  lock.unlock();
  changed_.notify_all();
}

void GaussianMappingThread::UpdateKeyframePose(std::uint32_t id, const Pose& T_world_cam) {
  std::unique_lock<std::mutex> lock(mutex_);
  RethrowWorkerError();
  RGBDS_CHECK(!finishing_ && !stopping_,
              "GaussianMappingThread: pose update of keyframe {} after Finish(), expected every "
              "update before it",
              id);
  Message message;
  message.kind = Message::Kind::kPoseUpdate;
  message.id = id;
  message.T_world_cam = T_world_cam;
  queue_.push_back(std::move(message));
  lock.unlock();
  changed_.notify_all();
}

void GaussianMappingThread::Finish(int final_iterations) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    RethrowWorkerError();
    RGBDS_CHECK(final_iterations >= 0,
                "GaussianMappingThread::Finish: final_iterations is {}, expected a non-negative "
                "count",
                final_iterations);
    RGBDS_CHECK(!finishing_, "GaussianMappingThread::Finish() called twice, expected once");
    finishing_ = true;
    final_iterations_ = final_iterations;
  }
  changed_.notify_all();
  worker_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  RethrowWorkerError();
}

void GaussianMappingThread::WithMapper(const std::function<void(GaussianMapper&)>& function) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    RethrowWorkerError();
    ++mapper_waiters_;
  }
  // Decrements the pending count however `function` exits, so the worker never stays paused.
  struct Release {
    GaussianMappingThread* self;
    ~Release() {
      {
        std::lock_guard<std::mutex> lock(self->mutex_);
        --self->mapper_waiters_;
      }
      self->changed_.notify_all();
    }
  } release{this};
  std::lock_guard<std::mutex> mapper_lock(mapper_mutex_);
  function(*mapper_);
}

GaussianMapperStats GaussianMappingThread::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

std::size_t GaussianMappingThread::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

std::size_t GaussianMappingThread::keyframes_behind() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_keyframes_ + (in_keyframe_budget_ ? 1 : 0);
}

std::vector<GaussianMappingThread::SeedingTime> GaussianMappingThread::seeding_times() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return seeding_times_;
}

bool GaussianMappingThread::CallMapper(const std::function<void(GaussianMapper&)>& call) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return stopping_ || mapper_waiters_ == 0; });
    if (stopping_) return false;
  }
  GaussianMapperStats stats;
  {
    std::lock_guard<std::mutex> mapper_lock(mapper_mutex_);
    call(*mapper_);
    stats = mapper_->stats();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  stats_ = stats;
  return true;
}

bool GaussianMappingThread::Apply(const Message& message) {
  if (message.kind == Message::Kind::kPoseUpdate) {
    return CallMapper([&message](GaussianMapper& mapper) {
      mapper.UpdateKeyframePose(message.id, message.T_world_cam);
    });
  }
  if (!CallMapper([&message](GaussianMapper& mapper) {
        mapper.AddKeyframe(message.id, message.T_world_cam, message.images);
      })) {
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seeding_times_.emplace_back(message.id, std::chrono::steady_clock::now());
  }
  // One call per iteration, so that WithMapper() and a stop get in between any two.
  for (int iteration = 0; iteration < options_.iterations_per_keyframe; ++iteration) {
    if (options_.new_keyframe_ends_budget) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queued_keyframes_ > 0 || finishing_) break;
    }
    if (!CallMapper([](GaussianMapper& mapper) { mapper.Train(1); })) return false;
  }
  return true;
}

void GaussianMappingThread::Run() {
  enum class Work { kMessage, kIdleIteration, kFinal };
  if (options_.nice > 0 && !LowerCurrentThreadPriority(options_.nice)) {
    spdlog::debug("GaussianMapping: could not lower the thread priority by {}", options_.nice);
  }
  try {
    while (true) {
      Message message;
      Work work = Work::kMessage;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [this] {
          return stopping_ || finishing_ || !queue_.empty() ||
                 (options_.train_when_idle && stats_.keyframes > 0);
        });
        if (stopping_) return;
        if (!queue_.empty()) {
          message = std::move(queue_.front());
          queue_.pop_front();
          if (message.kind == Message::Kind::kKeyframe) {
            --queued_keyframes_;
            in_keyframe_budget_ = true;  // from the queue into its budget, never neither
          }
        } else {
          work = finishing_ ? Work::kFinal : Work::kIdleIteration;
        }
      }
      switch (work) {
        case Work::kMessage:
          // A keyframe left the queue: a producer blocked on a full queue may go on.
          if (message.kind == Message::Kind::kKeyframe) changed_.notify_all();
          if (!Apply(message)) return;
          if (message.kind == Message::Kind::kKeyframe) {
            std::lock_guard<std::mutex> lock(mutex_);
            in_keyframe_budget_ = false;
          }
          break;
        case Work::kIdleIteration:
          if (!CallMapper([](GaussianMapper& mapper) { mapper.Train(1); })) return;
          break;
        case Work::kFinal:
          for (int iteration = 0; iteration < final_iterations_; ++iteration) {
            if (!CallMapper([](GaussianMapper& mapper) { mapper.Train(1); })) return;
          }
          return;
      }
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      worker_error_ = std::current_exception();
      queue_.clear();
      queued_keyframes_ = 0;
      in_keyframe_budget_ = false;
    }
    changed_.notify_all();
  }
}

}  // namespace rgbds

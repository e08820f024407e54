#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {

struct GaussianMappingThreadOptions {
  // Keyframes waiting for the mapper; AddKeyframe() blocks while the queue is full, so a producer
  // that outruns the mapper is slowed to its pace instead of growing memory without bound.
  std::size_t queue_capacity = 4;
  // Optimiser steps run after each keyframe before the next queued message is taken (so the
  // result does not depend on timing: the same inputs give the same map).
  int iterations_per_keyframe = 50;
  // When the queue is empty and the keyframe's budget is spent, keep training (the full system:
  // mapping uses idle time) instead of waiting. Makes the iteration count timing-dependent.
  bool train_when_idle = false;
  // Live pacing: a keyframe waiting in the queue (or Finish()) ends the current keyframe's
  // per-keyframe iterations early, so that every keyframe is seeded as soon as the mapper can
  // take it (a live camera does not wait for the mapper). The iterations a keyframe gets then
  // depend on timing; idle training (train_when_idle) fills the time between keyframes.
  bool new_keyframe_ends_budget = false;
  // Nice steps of the worker (and of the OpenMP threads it starts, which inherit them): the
  // full system lowers it so that tracking keeps its pace on a machine with few cores.
  int nice = 0;
};

// The GaussianMapping thread: a GaussianMapper driven by one worker thread through a bounded
// message queue (new keyframes, keyframe pose updates). Messages are applied in the order they
// were sent. Every public member may be called from any thread.
//
// Errors: an exception thrown by the mapper on the worker thread stops the worker (queued
// messages are dropped, blocked producers wake up); it is rethrown, as the original exception, by
// the next AddKeyframe(), UpdateKeyframePose(), Finish() or WithMapper() call of any producer, and
// by every call after it, so a failure is never silent.
class GaussianMappingThread {
 public:
  GaussianMappingThread(std::unique_ptr<GaussianMapper> mapper,
                        const GaussianMappingThreadOptions& options);
  // Stops the worker (discarding queued messages) if Finish() was not called.
  ~GaussianMappingThread();

  GaussianMappingThread(const GaussianMappingThread&) = delete;
  GaussianMappingThread& operator=(const GaussianMappingThread&) = delete;

  // Queues a keyframe (the images are shared, not copied: the caller must not write into them
  // afterwards). Blocks while the queue is full.
  void AddKeyframe(std::uint32_t id, const Pose& T_world_cam, const ImagePyramidInput& images);
  // Queues a pose correction of a keyframe already sent (never blocks: corrections are small).
  void UpdateKeyframePose(std::uint32_t id, const Pose& T_world_cam);

  // Applies every queued message with its iteration budget, runs `final_iterations` refinement
  // steps, and stops the worker. Later calls to AddKeyframe() / UpdateKeyframePose() throw.
  void Finish(int final_iterations);

  // Runs `function` on the mapper while the worker is paused between two iterations (renders,
  // exports, statistics from another thread); also after Finish(). `function` must not call this
  // object's members.
  void WithMapper(const std::function<void(GaussianMapper&)>& function);

  // The mapper's statistics (a snapshot, cheap: refreshed by the worker after each iteration).
  GaussianMapperStats stats() const;
  std::size_t queued() const;  // messages waiting
  // Keyframes not yet fully taken in: those queued and the one whose per-keyframe iterations
  // are running (0 once the worker has stopped or failed).
  std::size_t keyframes_behind() const;
  // When each keyframe's seeding finished (its AddKeyframe returned), in the order of seeding.
  using SeedingTime = std::pair<std::uint32_t, std::chrono::steady_clock::time_point>;
  std::vector<SeedingTime> seeding_times() const;

 private:
  struct Message {
    enum class Kind { kKeyframe, kPoseUpdate } kind = Kind::kKeyframe;
    std::uint32_t id = 0;
    Pose T_world_cam;
    ImagePyramidInput images;
  };

  void Run();
  // Applies one message with its iteration budget; false when the worker was told to stop.
  bool Apply(const Message& message);
  // Waits until no WithMapper() call is pending, then runs `call` on the mapper with
  // mapper_mutex_ held and refreshes the stats snapshot; false (nothing run) when stopping.
  bool CallMapper(const std::function<void(GaussianMapper&)>& call);
  void RethrowWorkerError();  // with mutex_ held

  std::unique_ptr<GaussianMapper> mapper_;
  GaussianMappingThreadOptions options_;

  // Held by whoever uses the mapper (the worker for one call, WithMapper() for its function),
  // never while waiting on mutex_'s condition: producers that only touch the queue never wait for
  // an iteration.
  std::mutex mapper_mutex_;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable changed_;
  // WithMapper() calls waiting for or holding the mapper; the worker starts no mapper call while
  // one is pending, so that a caller is not starved by a worker relocking mapper_mutex_ at once.
  int mapper_waiters_ = 0;
  std::deque<Message> queue_;
  std::size_t queued_keyframes_ = 0;
  bool in_keyframe_budget_ = false;  // a keyframe's per-keyframe iterations are running
  std::vector<SeedingTime> seeding_times_;
  bool finishing_ = false;
  bool stopping_ = false;
  int final_iterations_ = 0;
  std::exception_ptr worker_error_;
  GaussianMapperStats stats_;
  std::thread worker_;
};

}  // namespace rgbds

#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "rgbds/io/dataset.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/loop_closer.h"
#include "rgbds/slam/tracker.h"

namespace rgbds::slam {

// The LocalMapping thread: a LocalMapper driven by one worker through a bounded keyframe queue.
// It is the tracker's KeyFrameSink. InsertKeyFrame() blocks only when `capacity` keyframes are
// already waiting (the tracker's keyframe decision keeps fewer than 3 queued).
//
// Errors: an exception on the worker stops it; it is rethrown by the next InsertKeyFrame(),
// Flush() or Stop() call.
//
// It is also loop closing's LocalMappingControl: Pause() waits until the keyframe in progress is
// done (asking a running BA to stop) and holds the queue until Resume().
class LocalMappingThread : public KeyFrameSink, public LocalMappingControl {
 public:
  // Called on the worker with each keyframe once it is mapped (the loop closing stage).
  using KeyFrameCallback = std::function<void(KeyFrame*)>;

  LocalMappingThread(std::unique_ptr<LocalMapper> mapper, std::size_t capacity = 8,
                     KeyFrameCallback on_mapped = {});
  // Stops the worker after the keyframes already queued.
  ~LocalMappingThread() override;

  LocalMappingThread(const LocalMappingThread&) = delete;
  LocalMappingThread& operator=(const LocalMappingThread&) = delete;

  bool AcceptsKeyFrames() const override;
  std::size_t QueuedKeyFrames() const override;
  void InterruptBundleAdjustment() override;
  void InsertKeyFrame(KeyFrame* keyframe) override;

  void Pause() override;
  void Resume() override;

  // Waits until every queued keyframe is processed.
  void Flush();
  // Flush(), then stops and joins the worker. Idempotent.
  void Stop();
  // A snapshot, refreshed after each keyframe.
  LocalMappingStats stats() const;

 private:
  void Run();
  void RethrowError() const;

  std::unique_ptr<LocalMapper> mapper_;
  std::size_t capacity_;
  KeyFrameCallback on_mapped_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<KeyFrame*> queue_;
  bool busy_ = false;
  int pauses_ = 0;
  bool stopping_ = false;
  std::exception_ptr error_;
  LocalMappingStats stats_;
  std::atomic<bool> abort_bundle_{false};
  std::thread worker_;
};

// Sequential mode: the tracker's keyframes are mapped at once, on the tracker's thread, with no
// BA interruption, then passed to the loop closer (may be null; its global BA should then run in
// the foreground), so a run is deterministic.
class InlineLocalMapping : public KeyFrameSink {
 public:
  explicit InlineLocalMapping(LocalMapper* mapper, LoopCloser* loop_closer = nullptr)
      : mapper_(mapper), loop_closer_(loop_closer) {}
  bool AcceptsKeyFrames() const override { return true; }
  std::size_t QueuedKeyFrames() const override { return 0; }
  void InterruptBundleAdjustment() override {}
  void InsertKeyFrame(KeyFrame* keyframe) override {
    mapper_->ProcessKeyFrame(keyframe);
    if (loop_closer_ != nullptr) loop_closer_->ProcessKeyFrame(keyframe);
  }

 private:
  LocalMapper* mapper_;
  LoopCloser* loop_closer_;
};

// The LoopClosing thread: a LoopCloser driven by one worker through an unbounded keyframe queue
// (local mapping must never block on it; loop detection is fast next to the mapping of a
// keyframe). Errors are rethrown like LocalMappingThread's.
class LoopClosingThread {
 public:
  explicit LoopClosingThread(LoopCloser* loop_closer);
  ~LoopClosingThread();
  LoopClosingThread(const LoopClosingThread&) = delete;
  LoopClosingThread& operator=(const LoopClosingThread&) = delete;

  void InsertKeyFrame(KeyFrame* keyframe);
  // Processes every queued keyframe, waits for a running global BA, stops the worker.
  // Idempotent.
  void Stop();

 private:
  void Run();

  LoopCloser* loop_closer_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<KeyFrame*> queue_;
  bool stopping_ = false;
  std::exception_ptr error_;
  std::thread worker_;
};

// Stops the LocalMapping and LoopClosing threads in the only safe order, also when an exception
// unwinds: local mapping first (it feeds loop closing), then loop closing (its global BA may ask
// local mapping to pause, which returns at once once that has stopped). Declare it after both
// threads and the loop closer, so that it runs before any of them is destroyed. Errors of the
// workers are rethrown by the explicit Stop() calls of the normal path, not here.
class StopMappingThreads {
 public:
  StopMappingThreads(LocalMappingThread* mapping, std::unique_ptr<LoopClosingThread>* loop_closing)
      : mapping_(mapping), loop_closing_(loop_closing) {}
  ~StopMappingThreads();
  StopMappingThreads(const StopMappingThreads&) = delete;
  StopMappingThreads& operator=(const StopMappingThreads&) = delete;

 private:
  LocalMappingThread* mapping_;
  std::unique_ptr<LoopClosingThread>* loop_closing_;
};

// The Tracking thread: a Tracker fed through a bounded frame queue (AddFrame() blocks while
// `capacity` frames wait), so reading and decoding the next frames overlaps tracking.
class TrackingThread {
 public:
  using FrameCallback = std::function<void(const FrameTrackingStats&)>;

  // `on_frame` (may be empty) is called on the tracking thread after each frame.
  TrackingThread(Tracker* tracker, FrameCallback on_frame, std::size_t capacity = 2);
  ~TrackingThread();

  TrackingThread(const TrackingThread&) = delete;
  TrackingThread& operator=(const TrackingThread&) = delete;

  void AddFrame(FrameData frame);
  // Tracks every queued frame, stops the worker and returns the statistics of all frames in
  // order. Rethrows an error of the worker.
  std::vector<FrameTrackingStats> Finish();

 private:
  void Run();

  Tracker* tracker_;
  FrameCallback on_frame_;
  std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<FrameData> queue_;
  bool stopping_ = false;
  std::exception_ptr error_;
  std::vector<FrameTrackingStats> stats_;
  std::thread worker_;
};

}  // namespace rgbds::slam

// The LocalMapping and Tracking threads: queue, flush, stop and error semantics on small inputs,
// and the threaded pipeline end to end on the synthetic sequence. tools/tsan.sh runs this
// executable under ThreadSanitizer.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "rgbds/core/error.h"
#include "rgbds/slam/slam_threads.h"
#include "slam_test_support.h"
#include "synthetic_run.h"

namespace rgbds::slam {
namespace {

// OpenCV's own worker pool is not instrumented for ThreadSanitizer and is not what these tests
// are about: OpenCV's parallel loops run on the calling thread.
class SerialOpenCv : public ::testing::Environment {
 public:
  void SetUp() override { cv::setNumThreads(0); }
};
::testing::Environment* const kSerialOpenCv = ::testing::AddGlobalTestEnvironment(new SerialOpenCv);

using test_support::CameraAt;

// Two keyframes 10 cm apart seeing the same 40 points with depth (kf0 creates them), connected,
// so that local BA over kf1 moves kf1 and calls the mapper's pose-update callback: the hook by
// which these tests block or fail the worker.
struct TwoKeyFrameMap {
  Map map;
  KeyFrame* kf0 = nullptr;
  KeyFrame* kf1 = nullptr;
};

void BuildTwoKeyFrames(TwoKeyFrameMap* scene) {
  const auto calibration = test_support::TestCalibration();
  test_support::DescriptorSource source(17);
  std::vector<Eigen::Vector3d> p_world;
  std::vector<cv::Mat> descriptors;
  for (int i = 0; i < 40; ++i) {
    p_world.emplace_back(-0.8 + 0.2 * (i % 8), -0.4 + 0.2 * (i / 8), 2.0 + 0.05 * (i % 3));
    descriptors.push_back(source.Next());
  }
  std::vector<KeyFrame*> keyframes;
  for (int k = 0; k < 2; ++k) {
    const Pose T_cam_world = CameraAt({0.1 * k, 0.0, 0.0});
    auto created = test_support::MakeKeyFrame(
        &scene->map, calibration,
        test_support::MakeFeatures(
            *calibration, test_support::ProjectedKeypoints(*calibration, T_cam_world, p_world,
                                                           descriptors, true)),
        T_cam_world);
    const Map::WriteLock lock = scene->map.LockForWriting();
    keyframes.push_back(scene->map.AddKeyFrame(created, lock));
  }
  const Map::WriteLock lock = scene->map.LockForWriting();
  for (std::size_t i = 0; i < p_world.size(); ++i) {
    const auto point =
        scene->map.CreateMapPoint(p_world[i], keyframes[0], static_cast<int>(i), lock);
    scene->map.AddObservation(point, keyframes[1], static_cast<int>(i), lock);
    scene->map.UpdatePointStatistics(point.get(), lock);
  }
  scene->map.UpdateConnections(keyframes[1], lock);
  scene->kf0 = keyframes[0];
  scene->kf1 = keyframes[1];
}

// A gate the worker waits at inside the pose-update callback, so that a test can look at the
// thread while it is busy.
class Gate {
 public:
  void Arrive() {
    std::unique_lock<std::mutex> lock(mutex_);
    ++arrivals_;
    changed_.notify_all();
    changed_.wait(lock, [&] { return open_; });
  }
  void WaitForArrivals(int count) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return arrivals_ >= count; });
  }
  void Open() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = true;
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  int arrivals_ = 0;
  bool open_ = false;
};

std::unique_ptr<LocalMapper> MapperWithCallback(Map* map,
                                                LocalMapper::PoseUpdateCallback callback) {
  auto mapper = std::make_unique<LocalMapper>(LocalMapperOptions{}, map);
  mapper->SetPoseUpdateCallback(std::move(callback));
  return mapper;
}

TEST(LocalMappingThread, FlushWaitsForEveryKeyFrameAndStopIsIdempotent) {
  TwoKeyFrameMap scene;
  BuildTwoKeyFrames(&scene);
  std::atomic<int> updates{0};
  LocalMappingThread mapping(
      MapperWithCallback(&scene.map, [&](const std::vector<KeyFramePoseUpdate>&) { ++updates; }));
  // One at a time: with another keyframe waiting the mapper skips fusion and BA.
  mapping.InsertKeyFrame(scene.kf0);
  mapping.Flush();
  EXPECT_EQ(mapping.stats().keyframes, 1u);
  mapping.InsertKeyFrame(scene.kf1);
  mapping.Flush();
  EXPECT_EQ(mapping.stats().keyframes, 2u);
  EXPECT_EQ(mapping.stats().bundle_adjustments, 2u);
  EXPECT_EQ(updates.load(), 2);
  EXPECT_TRUE(mapping.AcceptsKeyFrames());
  EXPECT_EQ(mapping.QueuedKeyFrames(), 0u);
  mapping.Flush();  // nothing queued: returns at once
  mapping.Stop();
  mapping.Stop();
  mapping.Flush();  // after Stop: returns (the worker is gone)
  EXPECT_EQ(mapping.stats().keyframes, 2u);
  EXPECT_THROW(mapping.InsertKeyFrame(scene.kf1), Error);
}

TEST(LocalMappingThread, DoesNotAcceptKeyFramesWhileBusy) {
  TwoKeyFrameMap scene;
  BuildTwoKeyFrames(&scene);
  Gate gate;
  LocalMappingThread mapping(MapperWithCallback(
      &scene.map, [&](const std::vector<KeyFramePoseUpdate>&) { gate.Arrive(); }));
  EXPECT_TRUE(mapping.AcceptsKeyFrames());
  mapping.InsertKeyFrame(scene.kf1);
  gate.WaitForArrivals(1);  // the worker is inside ProcessKeyFrame (its BA callback)
  EXPECT_FALSE(mapping.AcceptsKeyFrames());
  EXPECT_EQ(mapping.QueuedKeyFrames(), 0u);
  mapping.InsertKeyFrame(scene.kf0);
  EXPECT_FALSE(mapping.AcceptsKeyFrames());
  EXPECT_EQ(mapping.QueuedKeyFrames(), 1u);
  mapping.InterruptBundleAdjustment();  // harmless while no BA runs
  gate.Open();
  mapping.Flush();
  EXPECT_TRUE(mapping.AcceptsKeyFrames());
  EXPECT_EQ(mapping.stats().keyframes, 2u);
  mapping.Stop();
}

TEST(LocalMappingThread, AnErrorOnTheWorkerIsRethrownByEveryLaterCall) {
  TwoKeyFrameMap scene;
  BuildTwoKeyFrames(&scene);
  LocalMappingThread mapping(
      MapperWithCallback(&scene.map, [&](const std::vector<KeyFramePoseUpdate>&) {
        throw std::runtime_error("pose update failed");
      }));
  mapping.InsertKeyFrame(scene.kf1);
  EXPECT_THROW(mapping.Flush(), std::runtime_error);
  EXPECT_THROW(mapping.InsertKeyFrame(scene.kf0), std::runtime_error);
  EXPECT_THROW(mapping.Stop(), std::runtime_error);
  EXPECT_THROW(mapping.Stop(), std::runtime_error);
  // The destructor (worker already finished) must not hang or throw.
}

TEST(LocalMappingThread, DestructionMapsTheQueuedKeyFrameFirst) {
  TwoKeyFrameMap scene;
  BuildTwoKeyFrames(&scene);
  std::atomic<int> updates{0};
  {
    LocalMappingThread mapping(
        MapperWithCallback(&scene.map, [&](const std::vector<KeyFramePoseUpdate>&) { ++updates; }));
    mapping.InsertKeyFrame(scene.kf1);
    // Destroyed at once, most likely before the worker took kf1 from the queue.
  }
  EXPECT_EQ(updates.load(), 1);
}

TEST(LocalMappingThread, RejectsAMissingMapperAndAZeroCapacity) {
  EXPECT_THROW(LocalMappingThread(nullptr), Error);
  Map map;
  EXPECT_THROW(LocalMappingThread(std::make_unique<LocalMapper>(LocalMapperOptions{}, &map), 0),
               Error);
}

// Black 320 x 240 frames: the tracker extracts nothing and stays uninitialised, which is all the
// queue tests need (the frames are cheap).
FrameData BlackFrame(std::size_t index) {
  FrameData frame;
  frame.index = index;
  frame.timestamp = 0.1 * static_cast<double>(index);
  frame.rgb = cv::Mat::zeros(240, 320, CV_8UC3);
  frame.depth = cv::Mat::zeros(240, 320, CV_32FC1);
  return frame;
}

struct TrackerOnBlackFrames {
  TrackerOnBlackFrames()
      : mapper(LocalMapperOptions{}, &map),
        sink(&mapper),
        tracker(TrackerOptions{}, PinholeCamera(320, 240, 160.0, 160.0, 159.5, 119.5), &map,
                &sink) {}
  Map map;
  LocalMapper mapper;
  InlineLocalMapping sink;
  Tracker tracker;
};

TEST(TrackingThread, StatisticsComeInFrameOrderAndFinishTwiceIsSafe) {
  TrackerOnBlackFrames pipeline;
  std::vector<std::size_t> seen;  // written on the tracking thread, read after Finish joined it
  TrackingThread tracking(&pipeline.tracker, [&](const FrameTrackingStats& stats) {
    seen.push_back(stats.frame_index);
  });
  constexpr std::size_t kFrames = 25;
  for (std::size_t i = 0; i < kFrames; ++i) tracking.AddFrame(BlackFrame(i));
  const std::vector<FrameTrackingStats> stats = tracking.Finish();
  ASSERT_EQ(stats.size(), kFrames);
  ASSERT_EQ(seen.size(), kFrames);
  for (std::size_t i = 0; i < kFrames; ++i) {
    EXPECT_EQ(stats[i].frame_index, i);
    EXPECT_DOUBLE_EQ(stats[i].timestamp, 0.1 * static_cast<double>(i));
    EXPECT_EQ(stats[i].state, TrackingState::kNotInitialised);
    EXPECT_EQ(seen[i], i);
  }
  const std::vector<FrameTrackingStats> again = tracking.Finish();
  EXPECT_EQ(again.size(), kFrames);
  EXPECT_THROW(tracking.AddFrame(BlackFrame(kFrames)), Error);
}

TEST(TrackingThread, DestructionWithoutFinishDoesNotHang) {
  TrackerOnBlackFrames pipeline;
  std::atomic<std::size_t> tracked{0};
  {
    TrackingThread tracking(&pipeline.tracker, [&](const FrameTrackingStats&) { ++tracked; });
    for (std::size_t i = 0; i < 10; ++i) tracking.AddFrame(BlackFrame(i));
  }
  // Frames still queued are dropped; those taken were tracked completely.
  EXPECT_LE(tracked.load(), 10u);
  EXPECT_EQ(pipeline.tracker.state(), TrackingState::kNotInitialised);
}

TEST(TrackingThread, AnErrorOfTheTrackerIsRethrown) {
  TrackerOnBlackFrames pipeline;
  TrackingThread tracking(&pipeline.tracker, {});
  FrameData broken = BlackFrame(0);
  broken.rgb = cv::Mat();  // the tracker throws: "frame image is empty"
  tracking.AddFrame(broken);
  // With a queue of 2 the error reaches AddFrame after at most three more frames.
  bool thrown = false;
  for (std::size_t i = 1; i <= 4 && !thrown; ++i) {
    try {
      tracking.AddFrame(BlackFrame(i));
    } catch (const Error&) {
      thrown = true;
    }
  }
  EXPECT_TRUE(thrown);
  EXPECT_THROW(tracking.Finish(), Error);
}

// ATE RMSE bound of the threaded run over the first 80 frames of the 150-frame loop at
// 320 x 240: measured 0.62 to 1.13 cm over 6 runs (the mapper's timing varies the keyframes);
// about 2x the worst.
constexpr double kThreadedAteBound = 0.025;

class ThreadedEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sequence_ = std::make_unique<test_support::SyntheticSequence>(); }
  static void TearDownTestSuite() { sequence_.reset(); }
  static std::unique_ptr<test_support::SyntheticSequence> sequence_;
};

std::unique_ptr<test_support::SyntheticSequence> ThreadedEndToEnd::sequence_;

TEST_F(ThreadedEndToEnd, TracksEveryFrameWithinTheAteBound) {
  const std::vector<FrameData> frames = sequence_->Frames(0, test_support::kTrackedFrames);
  const test_support::RunResult result = test_support::RunThreaded(
      test_support::TestTrackerOptions(sequence_->settings()), sequence_->camera(), frames);
  ASSERT_EQ(result.stats.size(), frames.size());
  std::size_t keyframes_made = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].frame_index, frames[i].index);
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i;
    keyframes_made += result.stats[i].keyframe ? 1 : 0;
  }
  EXPECT_GT(keyframes_made, 1u);
  EXPECT_EQ(result.mapping.keyframes, keyframes_made);  // Stop() mapped every one
  EXPECT_GT(result.keyframes, 1u);
  EXPECT_GT(result.map_points, 500u);
  ASSERT_EQ(result.trajectory.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(result.trajectory[i].timestamp, frames[i].timestamp);
  }
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kThreadedAteBound);
}

TEST_F(ThreadedEndToEnd, AYoungMapRestartedWhileTheMapperRunsDoesNotBreakTracking) {
  // Frames 4 to 7 black: the tracker clears the map (Map::Clear) while the mapping thread may
  // still be working on the old map's keyframes, then starts a new map at frame 8.
  std::vector<FrameData> frames = sequence_->Frames(0, 40);
  for (std::size_t i = 4; i < 8; ++i) frames[i] = test_support::Blanked(frames[i], true, true);
  const test_support::RunResult result = test_support::RunThreaded(
      test_support::TestTrackerOptions(sequence_->settings()), sequence_->camera(), frames);
  ASSERT_EQ(result.stats.size(), frames.size());
  EXPECT_TRUE(result.stats[8].new_map);
  for (std::size_t i = 8; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i;
  }
  ASSERT_EQ(result.trajectory.size(), 32u);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kThreadedAteBound);
}

TEST_F(ThreadedEndToEnd, TheLoopClosingThreadClosesTheLoopWhileTrackingGoesOn) {
  // The whole loop with the drift hook (odometry horizon and 0.3 degrees per keyframe, as in
  // loop_closer_test.cc): the LoopClosing thread pauses local mapping for the correction and runs
  // the global BA on its own thread while tracking goes on. (With threads the hook's turns race
  // with local BA write-backs, so the drift is less exact than in the sequential test.)
  // The loop, then its first 30 frames again (the path is periodic: frame 150 would be frame
  // 0), so that the revisit lasts long enough for any keyframe timing of the threads.
  std::vector<FrameData> frames = sequence_->Frames(0, sequence_->size());
  const double period = frames[1].timestamp - frames[0].timestamp;
  for (std::size_t i = 0; i < 30; ++i) {
    FrameData frame = sequence_->Frame(i);
    frame.timestamp = frames.back().timestamp + period;
    frames.push_back(frame);
  }
  TrackerOptions options = test_support::TestTrackerOptions(sequence_->settings());
  options.odometry_horizon_keyframes = 3;
  options.drift_degrees_per_keyframe = 0.3;
  test_support::LoopSetup loop;
  loop.local_mapping.horizon_keyframes = 3;
  const test_support::RunResult result =
      test_support::RunThreaded(options, sequence_->camera(), frames, &loop);
  ASSERT_EQ(result.stats.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i;
  }
  ASSERT_TRUE(result.loops.has_value());
  ASSERT_FALSE(result.loops->loops.empty())
      << result.loops->queries << " queries, " << result.loops->candidates << " candidates, "
      << result.loops->rejected_geometry << " rejected by geometry";
  for (const LoopClosure& closure : result.loops->loops) {
    EXPECT_TRUE(closure.global_bundle_applied || closure.global_bundle_aborted);
    EXPECT_GE(closure.correction_end, closure.correction_start);
  }
  const double ate_closed =
      test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames));
  EXPECT_LT(ate_closed, kThreadedAteBound);

  // The same threaded run without the LoopClosing thread keeps the drift: the hook must really
  // have drifted (else the test above proves nothing about the correction) and the loop must
  // at least halve the ATE, as in the sequential loop_closer_test.cc.
  test_support::LoopSetup open = loop;
  open.loop_closing = false;
  const test_support::RunResult drifted =
      test_support::RunThreaded(options, sequence_->camera(), frames, &open);
  const double ate_drifted =
      test_support::AteRmse(drifted.trajectory, sequence_->ReferenceOf(frames));
  std::printf("threaded ATE RMSE with loop closing %.2f cm, without %.2f cm\n", 100.0 * ate_closed,
              100.0 * ate_drifted);
  test_support::ExpectLoopClosingHalvesTheDrift(ate_closed, ate_drifted);
}

TEST(LoopClosingThread, StopIsIdempotentAndDestructionWithoutStopDoesNotHang) {
  Map map;
  LoopCloser closer(LoopClosingOptions{}, &map, nullptr);
  {
    LoopClosingThread thread(&closer);
    thread.Stop();
    thread.Stop();
    EXPECT_THROW(thread.InsertKeyFrame(nullptr), Error);
  }
  { LoopClosingThread thread(&closer); }
  EXPECT_THROW(LoopClosingThread(nullptr), Error);
}

}  // namespace
}  // namespace rgbds::slam

// The full system (Tracking, LocalMapping, LoopClosing, GaussianMapping) on the synthetic loop at
// 320 x 240: every frame tracked, the Gaussian map's keyframes where the map database has them
// after every correction, determinism of the sequential mode, and shutdown on every path.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "rgbds/app/system.h"
#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"
#include "system_test_support.h"

namespace rgbds::app {
namespace {

using test_support::Sequence;
using test_support::TestOptions;

struct Outcome {
  SystemResult result;
  Trajectory trajectory;
  std::size_t gaussians = 0;
  std::size_t gaussian_keyframes = 0;
  // Largest difference between a keyframe's pose in the Gaussian map and in the map database
  // (translation in metres; rotation as the Frobenius norm of the difference).
  double max_translation_difference = 0.0;
  double max_rotation_difference = 0.0;
  std::size_t compared_keyframes = 0;
};

Outcome RunSystem(const SystemOptions& options, std::size_t frames) {
  System system(options, Sequence().camera(), &features::DefaultVocabulary());
  for (std::size_t index = 0; index < frames; ++index) system.AddFrame(Sequence().Frame(index));
  Outcome outcome;
  outcome.result = system.Finish();
  outcome.trajectory = system.EstimatedTrajectory();
  system.WithGaussianMap([&](GaussianMapper& map) {
    outcome.gaussians = map.model().size();
    outcome.gaussian_keyframes = map.stats().keyframes;
    const slam::Map::ReadLock lock = system.map().LockForReading();
    std::vector<slam::KeyFrame*> keyframes = system.map().KeyFrames();
    for (slam::KeyFrame* culled : system.map().CulledKeyFrames()) keyframes.push_back(culled);
    for (const slam::KeyFrame* keyframe : keyframes) {
      const auto id = static_cast<std::uint32_t>(keyframe->id);
      if (!map.HasKeyframe(id)) continue;
      const Pose in_map = system.map().KeyFramePose(keyframe).inverse();
      const Pose in_gaussians = map.KeyframePose(id);
      outcome.max_translation_difference =
          std::max(outcome.max_translation_difference,
                   (in_map.translation() - in_gaussians.translation()).norm());
      outcome.max_rotation_difference = std::max(outcome.max_rotation_difference,
                                                 (in_map.linear() - in_gaussians.linear()).norm());
      ++outcome.compared_keyframes;
    }
  });
  return outcome;
}

void ExpectConsistent(const Outcome& outcome, std::size_t frames) {
  ASSERT_EQ(outcome.result.frames.size(), frames);
  for (const slam::FrameTrackingStats& stats : outcome.result.frames) {
    EXPECT_EQ(stats.state, slam::TrackingState::kOk) << "frame " << stats.frame_index;
  }
  EXPECT_EQ(outcome.trajectory.size(), frames);
  EXPECT_GE(outcome.gaussian_keyframes, 3u);
  EXPECT_EQ(outcome.compared_keyframes, outcome.gaussian_keyframes)
      << "every keyframe GaussianMapping has is in the map database";
  EXPECT_GT(outcome.gaussians, 1000u);
  EXPECT_EQ(outcome.result.gaussian.iterations,
            static_cast<long long>(outcome.gaussian_keyframes) * 4 + 10);
  // After local BA, loop closing and the final BA, the Gaussian map's keyframes are where the
  // map database has them: every correction was forwarded.
  EXPECT_LT(outcome.max_translation_difference, 1e-9);
  EXPECT_LT(outcome.max_rotation_difference, 1e-9);
  ASSERT_TRUE(outcome.result.final_bundle.has_value());
  EXPECT_FALSE(outcome.result.final_bundle->updates.empty());
}

TEST(SystemTest, SequentialRunTracksEveryFrameAndKeepsTheGaussianKeyframesOnTheMap) {
  const Outcome outcome = RunSystem(TestOptions(/*sequential=*/true), 40);
  ExpectConsistent(outcome, 40);
}

TEST(SystemTest, ThreadedRunTracksEveryFrameAndKeepsTheGaussianKeyframesOnTheMap) {
  const Outcome outcome = RunSystem(TestOptions(/*sequential=*/false), 40);
  ExpectConsistent(outcome, 40);
}

TEST(SystemTest, SequentialRunIsDeterministic) {
  const Outcome first = RunSystem(TestOptions(true), 25);
  const Outcome second = RunSystem(TestOptions(true), 25);
  ASSERT_EQ(first.trajectory.size(), second.trajectory.size());
  for (std::size_t i = 0; i < first.trajectory.size(); ++i) {
    EXPECT_EQ(first.trajectory[i].T_world_cam.matrix(), second.trajectory[i].T_world_cam.matrix())
        << "frame " << i;
  }
  EXPECT_EQ(first.gaussians, second.gaussians);
  EXPECT_EQ(first.result.gaussian.last_loss.total, second.result.gaussian.last_loss.total);
}

// The offline pace (SystemOptions::gaussian_max_lag): AddFrame() holds the stream back while
// GaussianMapping lags, so the mapper's queue stays short. Without the wait this sequence (a
// keyframe every few frames, tracked in ~10 ms each, 30 iterations of ~10 ms per keyframe) runs
// several keyframes ahead of the mapper (9 queued when measured, 1 with the wait). Not named
// Threaded*: tools/tsan.sh runs those, and these 600 iterations take many minutes under
// ThreadSanitizer; the threaded runs there wait for the mapper at the default lag too.
TEST(SystemTest, PacedRunWaitsForGaussianMappingWhenItLags) {
  for (const std::size_t max_lag : {std::size_t{0}, std::size_t{1}}) {
    SCOPED_TRACE(testing::Message() << "max lag " << max_lag);
    SystemOptions options = TestOptions(false);
    options.iterations_per_keyframe = 30;
    options.gaussian_max_lag = max_lag;
    System system(options, Sequence().camera(), &features::DefaultVocabulary());
    std::size_t worst_queue = 0;
    for (std::size_t index = 0; index < 40; ++index) {
      system.AddFrame(Sequence().Frame(index));
      const SystemStatus status = system.status();
      worst_queue =
          std::max(worst_queue, status.gaussian_keyframes_sent - status.gaussian.keyframes);
    }
    const SystemStatus stream_end = system.status();
    const SystemResult result = system.Finish();
    EXPECT_EQ(result.frames.size(), 40u);
    if (max_lag == 0) {
      EXPECT_EQ(stream_end.mapping_wait_seconds, 0.0);
      EXPECT_GE(worst_queue, 3u) << "the test's premise: unpaced, the mapper falls behind";
    } else {
      EXPECT_GT(stream_end.mapping_wait_seconds, 0.0);
      // Checked before each frame is queued; the keyframe local mapping works on and those of
      // the frames still in the tracker (at most three) may add to it by the time status()
      // reads, but never as many as an unpaced run queues.
      EXPECT_LE(worst_queue, max_lag + 3) << "the mapper's queue must stay short";
    }
    EXPECT_EQ(system.KeyframeSeedingDelays().size(), result.gaussian.keyframes);
  }
}

TEST(SystemTest, DestroyedWithoutFinishStopsEveryThread) {
  // An exception between AddFrame() and Finish() destroys the system with work queued: the
  // destructor must stop every thread without hanging or crashing.
  for (const bool sequential : {false, true}) {
    System system(TestOptions(sequential), Sequence().camera(), &features::DefaultVocabulary());
    for (std::size_t index = 0; index < 12; ++index) system.AddFrame(Sequence().Frame(index));
  }
  SUCCEED();
}

TEST(SystemTest, FinishIsOnceAndFramesComeBeforeIt) {
  SystemOptions options = TestOptions(false);
  options.gaussian_mapping = false;
  System system(options, Sequence().camera(), &features::DefaultVocabulary());
  system.AddFrame(Sequence().Frame(0));
  const SystemResult result = system.Finish();
  EXPECT_EQ(result.frames.size(), 1u);
  EXPECT_FALSE(system.has_gaussian_map());
  EXPECT_THROW(system.AddFrame(Sequence().Frame(1)), Error);
  EXPECT_THROW(system.Finish(), Error);
  EXPECT_THROW(system.WithGaussianMap([](GaussianMapper&) {}), Error);
}

TEST(SystemTest, OptionsOutOfRangeAreRefused) {
  SystemOptions options = TestOptions(false);
  options.mapping_nice = 25;
  EXPECT_THROW(options.Check(), Error);
  options = TestOptions(false);
  options.final_iterations = -1;
  EXPECT_THROW(options.Check(), Error);
  options = TestOptions(false);
  options.gaussian_queue_capacity = 0;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace rgbds::app

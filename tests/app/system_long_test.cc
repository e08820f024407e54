// The System's longer runs: the whole loop with the drift hook, closed in the Gaussian map too,
// and the offline pace against a lagging Gaussian mapper. Their own executable, labelled `long`:
// tools/sanitize.sh leaves them out (minutes under ASan; the correction paths they use run there
// in tests/slam/gaussian_follow_test.cc and the shorter System tests).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <vector>

#include "rgbds/app/system.h"
#include "rgbds/features/vocabulary.h"
#include "system_run.h"
#include "system_test_support.h"

namespace rgbds::app {
namespace {

using test_support::Outcome;
using test_support::RunSystem;
using test_support::Sequence;
using test_support::TestOptions;

// The drift hook (the tracker turns each new keyframe by 0.3 degrees and sees only the newest 3
// keyframes, as in tests/slam/loop_closer_test.cc) over the whole loop and its first 30 frames
// again: with loop closing the correction reaches the Gaussian map (its keyframes, and with them
// their Gaussians, move with the map database's), so that at the revisited frames the map
// renders the start's Gaussians and the revisit's in agreement; without it they disagree by the
// drift.
TEST(SystemTest, ALoopClosedInTheMapDatabaseIsClosedInTheGaussianMap) {
  std::vector<FrameData> frames = Sequence().Frames(0, Sequence().size());
  const double period = frames[1].timestamp - frames[0].timestamp;
  std::vector<std::size_t> revisit;
  for (std::size_t i = 0; i < 30; ++i) {
    FrameData frame = Sequence().Frame(i);
    frame.timestamp = frames.back().timestamp + period;
    revisit.push_back(frames.size());
    frames.push_back(frame);
  }
  SystemOptions options = TestOptions(/*sequential=*/true);
  options.tracker.odometry_horizon_keyframes = 3;
  options.tracker.drift_degrees_per_keyframe = 0.3;
  options.local_mapping.horizon_keyframes = 3;
  // No final BA: over the whole map it removes most of the open run's drift by itself (18.7 cm
  // without it, 0.7 cm with it), and the comparison is about the loop correction.
  options.final_bundle_iterations = 0;
  const Outcome closed = RunSystem(options, frames, revisit);
  options.loop_closing = false;
  const Outcome open = RunSystem(options, frames, revisit);

  ASSERT_TRUE(closed.result.loop_closing.has_value());
  EXPECT_FALSE(closed.result.loop_closing->loops.empty()) << "no loop was closed";
  ASSERT_EQ(closed.trajectory.size(), frames.size());
  for (const slam::FrameTrackingStats& stats : closed.result.frames) {
    EXPECT_EQ(stats.state, slam::TrackingState::kOk) << "frame " << stats.frame_index;
  }
  // The Gaussian map's keyframes are where the corrected map database has them.
  EXPECT_EQ(closed.compared_keyframes, closed.gaussian_keyframes);
  EXPECT_LT(closed.max_translation_difference, 1e-9);
  EXPECT_LT(closed.max_rotation_difference, 1e-9);
  std::printf("loop closed: ATE %.2f cm, PSNR at the revisit %.2f dB; open: %.2f cm, %.2f dB\n",
              100.0 * closed.ate, closed.psnr, 100.0 * open.ate, open.psnr);
  slam::test_support::ExpectLoopClosingHalvesTheDrift(closed.ate, open.ate);
  // Sequential runs are deterministic: measured 2026-12-24 ATE 0.45 cm closed, 18.71 cm open;
  // PSNR at the revisit 17.99 dB closed, 17.18 open (+0.81 dB). Half that gain is the bound.
  EXPECT_GT(closed.psnr, open.psnr + 0.4);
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

}  // namespace
}  // namespace rgbds::app

// The full system (Tracking, LocalMapping, LoopClosing, GaussianMapping) on the synthetic loop at
// 320 x 240: every frame tracked, the Gaussian map's keyframes where the map database has them
// after every correction, ATE and PSNR bounds, determinism of the sequential mode, and shutdown
// on every path (the longer runs are in system_long_test.cc).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "rgbds/app/system.h"
#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"
#include "system_run.h"
#include "system_test_support.h"

namespace rgbds::app {
namespace {

using test_support::ExpectConsistent;
using test_support::Outcome;
using test_support::RunSystem;
using test_support::Sequence;
using test_support::TestOptions;

Outcome RunSystem(const SystemOptions& options, std::size_t frames) {
  std::vector<std::size_t> every_5;
  for (std::size_t k = 0; k < frames; k += 5) every_5.push_back(k);
  return RunSystem(options, Sequence().Frames(0, frames), every_5);
}

// Quality bounds of the 40-frame runs (ATE, and the PSNR every-5 of the small test map: 4
// iterations per keyframe on a 4-pixel grid), measured 2026-12-24: sequential 0.374 cm and
// 19.08 dB (deterministic), threaded 0.29-0.38 cm and 19.09-19.51 dB over 7 runs. The bounds:
// twice the worst ATE, 1.5 dB below the worst PSNR. A tracker off by centimetres, or a map that
// does not follow its keyframes (misaligned renders), falls outside them.
constexpr double kMaxAte = 0.0075;  // m
constexpr double kMinPsnr = 17.5;   // dB

TEST(SystemTest, SequentialRunTracksEveryFrameAndKeepsTheGaussianKeyframesOnTheMap) {
  const Outcome outcome = RunSystem(TestOptions(/*sequential=*/true), 40);
  ExpectConsistent(outcome, 40);
  std::printf("sequential: ATE %.3f cm, PSNR every-5 %.2f dB\n", 100.0 * outcome.ate, outcome.psnr);
  EXPECT_LT(outcome.ate, kMaxAte);
  EXPECT_GT(outcome.psnr, kMinPsnr);
}

TEST(SystemTest, ThreadedRunTracksEveryFrameAndKeepsTheGaussianKeyframesOnTheMap) {
  const Outcome outcome = RunSystem(TestOptions(/*sequential=*/false), 40);
  ExpectConsistent(outcome, 40);
  std::printf("threaded: ATE %.3f cm, PSNR every-5 %.2f dB\n", 100.0 * outcome.ate, outcome.psnr);
  EXPECT_LT(outcome.ate, kMaxAte);
  EXPECT_GT(outcome.psnr, kMinPsnr);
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

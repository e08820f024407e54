// The progress line of long commands (src/app/progress.cc): durations, the time left, the line,
// and polling a blocking call.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "commands.h"

namespace rgbds::app {
namespace {

TEST(Progress, FormatsDurations) {
  EXPECT_EQ(FormatDuration(0.0), "0s");
  EXPECT_EQ(FormatDuration(-3.0), "0s");
  EXPECT_EQ(FormatDuration(45.4), "45s");
  EXPECT_EQ(FormatDuration(59.6), "1m00s");
  EXPECT_EQ(FormatDuration(187.0), "3m07s");
  EXPECT_EQ(FormatDuration(7500.0), "2h05m");
}

TEST(Progress, TimeLeftAssumesTheRateSoFar) {
  EXPECT_FALSE(SecondsLeft(10.0, 0, 100).has_value());
  EXPECT_FALSE(SecondsLeft(10.0, 101, 100).has_value());
  EXPECT_DOUBLE_EQ(*SecondsLeft(10.0, 25, 100), 30.0);
  EXPECT_DOUBLE_EQ(*SecondsLeft(10.0, 100, 100), 0.0);
}

TEST(Progress, TheLineSaysWhatIsDoneAndWhatIsLeft) {
  EXPECT_EQ(ProgressLine("refine", "iteration", 250, 1000, "Gaussians 5", 20.0),
            "refine: iteration 250/1000  Gaussians 5  ~1m00s left");
  EXPECT_EQ(ProgressLine("map", "frame", 0, 20, "", 3.0), "map: frame 0/20");
  EXPECT_EQ(ProgressLine("map", "frame", 20, 20, "", 612.0), "map: frame 20/20  done in 10m12s");
}

TEST(Progress, PollingRunsWhileTheWorkBlocksAndOnceAfter) {
  std::atomic<bool> working{false};
  std::atomic<int> polls_during{0};
  int polls_after = 0;
  WithProgressPolling(
      [&] {
        working = true;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        working = false;
      },
      [&] {
        if (working) {
          ++polls_during;
        } else {
          ++polls_after;
        }
      },
      std::chrono::milliseconds(10));
  EXPECT_GE(polls_during.load(), 3);
  EXPECT_GE(polls_after, 1);  // the final poll after the work returned

  int polls = 0;
  EXPECT_THROW(WithProgressPolling([] { throw std::runtime_error("failed"); }, [&] { ++polls; },
                                   std::chrono::milliseconds(10)),
               std::runtime_error);
  EXPECT_EQ(polls, 0);
}

}  // namespace
}  // namespace rgbds::app

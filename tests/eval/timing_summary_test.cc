#include "rgbds/eval/timing_summary.h"

#include <gtest/gtest.h>

namespace rgbds {
namespace {

TEST(TimingSummary, DerivesRatesFromRecordedTimes) {
  RunTiming timing;
  // 20 frames: 1..20 ms. Mean 10.5, median (10 + 11) / 2, nearest-rank p95 = the 19th value.
  for (int i = 1; i <= 20; ++i) timing.tracking_ms.push_back(i);
  timing.mapping_iterations = 3000;
  timing.mapping_seconds = 60;
  timing.frames = 300;
  timing.keyframes_mapped = 30;
  timing.peak_memory_mb = 900;
  const TimingSummary summary = SummariseTiming(timing);
  EXPECT_EQ(summary.tracked_frames, 20u);
  EXPECT_DOUBLE_EQ(*summary.tracking_ms_mean, 10.5);
  EXPECT_DOUBLE_EQ(*summary.tracking_ms_median, 10.5);
  EXPECT_DOUBLE_EQ(*summary.tracking_ms_p95, 19.0);
  EXPECT_DOUBLE_EQ(*summary.tracking_fps, 1000.0 / 10.5);
  EXPECT_DOUBLE_EQ(*summary.mapping_iterations_per_second, 50.0);
  EXPECT_DOUBLE_EQ(*summary.mapping_fps, 5.0);
  EXPECT_DOUBLE_EQ(*summary.keyframes_mapped_per_second, 0.5);
  EXPECT_DOUBLE_EQ(*summary.peak_memory_mb, 900.0);
  EXPECT_FALSE(summary.wall_seconds.has_value());
}

TEST(TimingSummary, MissingFiguresStayMissing) {
  RunTiming timing;
  timing.mapping_iterations = 10;  // no mapping_seconds: no rate
  const TimingSummary summary = SummariseTiming(timing);
  EXPECT_EQ(summary.tracked_frames, 0u);
  EXPECT_FALSE(summary.tracking_fps.has_value());
  EXPECT_FALSE(summary.mapping_iterations_per_second.has_value());
  RunTiming odd;
  odd.tracking_ms = {4.0, 1.0, 9.0};
  EXPECT_DOUBLE_EQ(*SummariseTiming(odd).tracking_ms_median, 4.0);
  EXPECT_DOUBLE_EQ(*SummariseTiming(odd).tracking_ms_p95, 9.0);
}

}  // namespace
}  // namespace rgbds

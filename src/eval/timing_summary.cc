#include "rgbds/eval/timing_summary.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "rgbds/eval/trajectory_metrics.h"

namespace rgbds {
namespace {

// Nearest-rank percentile (the smallest value with at least `fraction` of the values <= it).
double NearestRankPercentile(std::vector<double> values, double fraction) {
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(fraction * values.size()));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

std::optional<double> Ratio(const std::optional<double>& numerator,
                            const std::optional<double>& denominator) {
  if (!numerator || !denominator || *denominator <= 0.0) return std::nullopt;
  return *numerator / *denominator;
}

}  // namespace

TimingSummary SummariseTiming(const RunTiming& timing) {
  TimingSummary summary;
  const std::vector<double>& times = timing.tracking_ms;
  summary.tracked_frames = times.size();
  if (!times.empty()) {
    const ErrorStatistics stats = ComputeStatistics(times);
    summary.tracking_ms_median = stats.median;
    summary.tracking_ms_p95 = NearestRankPercentile(times, 0.95);
    summary.tracking_ms_mean = stats.mean;
    if (stats.mean > 0.0) summary.tracking_fps = 1000.0 / stats.mean;
  }
  summary.mapping_iterations_per_second = Ratio(timing.mapping_iterations, timing.mapping_seconds);
  summary.mapping_fps = Ratio(timing.frames, timing.mapping_seconds);
  summary.keyframes_mapped_per_second = Ratio(timing.keyframes_mapped, timing.mapping_seconds);
  summary.wall_seconds = timing.wall_seconds;
  summary.peak_memory_mb = timing.peak_memory_mb;
  return summary;
}

}  // namespace rgbds

#pragma once

#include <optional>

#include "rgbds/eval/run_folder.h"

namespace rgbds {

// Speed figures derived from a run's timing.json, as metrics.json reports them.
struct TimingSummary {
  std::size_t tracked_frames = 0;            // entries of tracking_ms
  std::optional<double> tracking_ms_median;  // per-frame tracking time
  std::optional<double> tracking_ms_p95;     // 95th percentile (nearest rank)
  std::optional<double> tracking_ms_mean;
  // Tracked frames per second of tracking time: 1000 / mean(tracking_ms). This is the tracker's
  // own throughput, as ORB-SLAM3 and Photo-SLAM report "tracking FPS".
  std::optional<double> tracking_fps;
  // Gaussian-mapping optimiser iterations per second of mapping time.
  std::optional<double> mapping_iterations_per_second;
  // Sequence frames per second of mapping time (frames / mapping_seconds): how fast the mapper
  // gets through the sequence, the quantity the RGBDS-SLAM paper calls mapping FPS.
  std::optional<double> mapping_fps;
  // Keyframes per second of mapping time.
  std::optional<double> keyframes_mapped_per_second;
  std::optional<double> wall_seconds;
  std::optional<double> peak_memory_mb;
};

TimingSummary SummariseTiming(const RunTiming& timing);

}  // namespace rgbds

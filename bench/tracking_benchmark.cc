// Tracking-thread time per frame against cv::ORB detect+compute on the same frames, same run.
//
//   rgbds_tracking_benchmark --config config/tum/fr1.yaml --dataset ../shared/data/tum_fr1_rpy_250
//
// The tracker runs in sequential mode (local mapping after each keyframe, on the same thread,
// timed separately and excluded), so both figures come from one thread on the same core, with the
// images already in memory: cv::ORB (same feature count, scale factor and levels, one OpenCV
// thread) is timed on each frame right before the tracker processes it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/eval/timing_summary.h"
#include "rgbds/io/dataset.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/slam_threads.h"
#include "rgbds/slam/tracker.h"

namespace {

// Median, mean and p95 of per-frame figures, as the evaluation reports tracking times.
rgbds::TimingSummary Summarise(const std::vector<double>& values) {
  rgbds::RunTiming timing;
  timing.tracking_ms = values;
  return rgbds::SummariseTiming(timing);
}

// One row of the table; returns the median.
double PrintRow(const char* label, const std::vector<double>& values) {
  const rgbds::TimingSummary summary = Summarise(values);
  fmt::print("{:<34} {:>10.2f} {:>10.2f} {:>10.2f}\n", label,
             summary.tracking_ms_median.value_or(0.0), summary.tracking_ms_mean.value_or(0.0),
             summary.tracking_ms_p95.value_or(0.0));
  return summary.tracking_ms_median.value_or(0.0);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Tracking time per frame against cv::ORB on the same frames");
  std::string config;
  std::string dataset_dir;
  std::size_t max_frames = 0;
  app.add_option("--config", config, "Settings file")->required();
  app.add_option("--dataset", dataset_dir, "Dataset folder")->required();
  app.add_option("--max-frames", max_frames, "Only the first N frames");
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    const rgbds::Settings settings = rgbds::LoadSettings(config);
    rgbds::DatasetOpenOptions open_options;
    open_options.settings = &settings;
    const auto dataset = rgbds::OpenDataset(dataset_dir, open_options);
    const std::size_t frames =
        max_frames > 0 ? std::min(max_frames, dataset->size()) : dataset->size();
    std::vector<rgbds::FrameData> images;
    for (std::size_t i = 0; i < frames; ++i) images.push_back(dataset->Load(i));

    const rgbds::OrbOptions& orb = settings.orb;
    cv::Ptr<cv::ORB> reference =
        cv::ORB::create(orb.n_features, static_cast<float>(orb.scale_factor), orb.n_levels);
    rgbds::slam::Map map;
    rgbds::slam::LocalMapper mapper(rgbds::slam::LocalMapperOptions{}, &map);
    rgbds::slam::InlineLocalMapping sink(&mapper);
    rgbds::slam::Tracker tracker(rgbds::slam::TrackerOptions::FromSettings(settings),
                                 dataset->camera(), &map, &sink);
    std::vector<double> orb_ms;
    std::vector<double> tracker_ms;
    std::vector<double> ratio;
    std::vector<double> extraction_ms;
    std::vector<double> matching_ms;
    std::size_t tracked = 0;
    for (const rgbds::FrameData& frame : images) {
      const auto start = std::chrono::steady_clock::now();
      cv::Mat gray;
      cv::cvtColor(frame.rgb, gray, cv::COLOR_RGB2GRAY);
      std::vector<cv::KeyPoint> keypoints;
      cv::Mat descriptors;
      reference->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
      orb_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count());
      const rgbds::slam::FrameTrackingStats stats = tracker.Track(frame);
      tracker_ms.push_back(stats.extraction_ms + stats.tracking_ms);
      extraction_ms.push_back(stats.extraction_ms);
      matching_ms.push_back(stats.tracking_ms);
      ratio.push_back(tracker_ms.back() / orb_ms.back());
      tracked += stats.state == rgbds::slam::TrackingState::kOk ? 1 : 0;
    }
    fmt::print("{} frames of {} ({} tracked), {} features\n", frames, dataset_dir, tracked,
               orb.n_features);
    fmt::print("{:<34} {:>10} {:>10} {:>10}\n", "per frame (ms)", "median", "mean", "p95");
    const double orb_median = PrintRow("cv::ORB detect+compute", orb_ms);
    const double tracker_median = PrintRow("tracker (extraction + tracking)", tracker_ms);
    PrintRow("  of which ORB extraction + depth", extraction_ms);
    PrintRow("  of which tracking", matching_ms);
    PrintRow("ratio tracker / cv::ORB (per frame)", ratio);
    fmt::print("ratio of the medians: {:.2f} (target <= 2)\n", tracker_median / orb_median);
  } catch (const rgbds::Error& error) {
    std::fprintf(stderr, "rgbds_tracking_benchmark: %s\n", error.what());
    return 1;
  }
  return 0;
}

// Tracking-thread time per frame against cv::ORB detect+compute on the same frames, and the
// tracker's accuracy and time in each depth mode, same run.
//
//   rgbds_tracking_benchmark --config config/tum/fr1.yaml --dataset ../shared/data/tum_fr1_rpy_250
//
// The tracker runs in sequential mode (local mapping after each keyframe, on the same thread,
// timed separately and excluded), so all figures come from one thread on the same core, with the
// images already in memory: cv::ORB (same feature count, scale factor and levels, one OpenCV
// thread) is timed on each frame right before the tracker processes it (first mode only). Then
// each mode tracks the same frames from scratch: ORB-SLAM's weighting of keypoint depths
// (Tracking.depthWeights false), the depth-aware weights, and those with the dense depth term
// (Tracking.denseDepth); each row gives the ATE (SE(3) and Sim(3) scale, against the dataset's
// reference trajectory) and the tracking time per frame (extraction + tracking: median, p95).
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
#include "rgbds/eval/trajectory_metrics.h"
#include "rgbds/features/vocabulary.h"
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

struct ModeResult {
  std::size_t tracked = 0;
  std::vector<double> tracker_ms;  // extraction + tracking per frame
  std::vector<double> extraction_ms;
  std::vector<double> matching_ms;
  rgbds::Trajectory trajectory;
};

// Tracks `images` from scratch with `options` (sequential: local mapping inline, excluded from
// the times); `before_each` runs before each frame, untimed.
template <typename BeforeEach>
ModeResult TrackAll(const std::vector<rgbds::FrameData>& images,
                    const rgbds::slam::TrackerOptions& options, const rgbds::PinholeCamera& camera,
                    BeforeEach before_each) {
  rgbds::slam::Map map;
  rgbds::slam::LocalMapper mapper(rgbds::slam::LocalMapperOptions{}, &map);
  rgbds::slam::InlineLocalMapping sink(&mapper);
  rgbds::slam::Tracker tracker(options, camera, &map, &sink, &rgbds::features::DefaultVocabulary());
  ModeResult result;
  for (const rgbds::FrameData& frame : images) {
    before_each(frame);
    const rgbds::slam::FrameTrackingStats stats = tracker.Track(frame);
    result.tracker_ms.push_back(stats.extraction_ms + stats.tracking_ms);
    result.extraction_ms.push_back(stats.extraction_ms);
    result.matching_ms.push_back(stats.tracking_ms);
    result.tracked += stats.state == rgbds::slam::TrackingState::kOk ? 1 : 0;
  }
  result.trajectory = tracker.EstimatedTrajectory();
  return result;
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
  double noise_scale = 0.0;
  app.add_option("--depth-noise-scale", noise_scale,
                 "Multiply the depth noise model's sigma (default: Tracking.depthNoiseScale)");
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
    const rgbds::slam::TrackerOptions defaults =
        rgbds::slam::TrackerOptions::FromSettings(settings);
    std::vector<double> orb_ms;
    const ModeResult first =
        TrackAll(images, defaults, dataset->camera(), [&](const rgbds::FrameData& frame) {
          const auto start = std::chrono::steady_clock::now();
          cv::Mat gray;
          cv::cvtColor(frame.rgb, gray, cv::COLOR_RGB2GRAY);
          std::vector<cv::KeyPoint> keypoints;
          cv::Mat descriptors;
          reference->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
          orb_ms.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                  .count());
        });
    std::vector<double> ratio;
    for (std::size_t i = 0; i < orb_ms.size(); ++i)
      ratio.push_back(first.tracker_ms[i] / orb_ms[i]);
    fmt::print("{} frames of {} ({} tracked), {} features, settings' modes\n", frames, dataset_dir,
               first.tracked, orb.n_features);
    fmt::print("{:<34} {:>10} {:>10} {:>10}\n", "per frame (ms)", "median", "mean", "p95");
    const double orb_median = PrintRow("cv::ORB detect+compute", orb_ms);
    const double tracker_median = PrintRow("tracker (extraction + tracking)", first.tracker_ms);
    PrintRow("  of which ORB extraction + depth", first.extraction_ms);
    PrintRow("  of which tracking", first.matching_ms);
    PrintRow("ratio tracker / cv::ORB (per frame)", ratio);
    fmt::print("ratio of the medians: {:.2f} (target <= 2)\n\n", tracker_median / orb_median);

    const rgbds::Trajectory reference_trajectory = dataset->ReferenceTrajectory();
    struct Mode {
      const char* name;
      bool depth_weights;
      bool dense;
    };
    const Mode modes[] = {{"ORB-SLAM depth weighting", false, false},
                          {"depth-aware weights", true, false},
                          {"depth-aware weights + dense term", true, true}};
    fmt::print("{:<34} {:>8} {:>10} {:>10} {:>10} {:>10}\n", "mode (sequential)", "tracked",
               "ATE cm", "Sim3 scale", "median ms", "p95 ms");
    for (const Mode& mode : modes) {
      rgbds::slam::TrackerOptions options = defaults;
      options.depth_weights = mode.depth_weights;
      options.dense.enabled = mode.dense;
      if (noise_scale > 0.0) {
        const rgbds::slam::DepthNoiseModel model;
        options.dense.noise.constant = model.constant * noise_scale;
        options.dense.noise.quadratic = model.quadratic * noise_scale;
      }
      const ModeResult result =
          TrackAll(images, options, dataset->camera(), [](const rgbds::FrameData&) {});
      std::string ate = "-", scale = "-";
      if (!reference_trajectory.empty() && result.trajectory.size() >= 3) {
        const rgbds::Association association = rgbds::AssociateByTimestamp(
            result.trajectory, reference_trajectory, settings.eval.max_time_difference);
        if (association.size() >= 3) {
          ate = fmt::format("{:.3f}", 100.0 * rgbds::ComputeAbsoluteTrajectoryError(
                                                  result.trajectory, reference_trajectory,
                                                  association, rgbds::AlignmentKind::kSE3)
                                                  .translation.rmse);
          scale = fmt::format("{:.4f}", rgbds::ComputeAbsoluteTrajectoryError(
                                            result.trajectory, reference_trajectory, association,
                                            rgbds::AlignmentKind::kSim3)
                                            .alignment.scale);
        }
      }
      const rgbds::TimingSummary time = Summarise(result.tracker_ms);
      fmt::print("{:<34} {:>8} {:>10} {:>10} {:>10.2f} {:>10.2f}\n", mode.name,
                 fmt::format("{}/{}", result.tracked, images.size()), ate, scale,
                 time.tracking_ms_median.value_or(0.0), time.tracking_ms_p95.value_or(0.0));
    }
  } catch (const rgbds::Error& error) {
    std::fprintf(stderr, "rgbds_tracking_benchmark: %s\n", error.what());
    return 1;
  }
  return 0;
}

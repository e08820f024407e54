// Quality of GaussianMapper against mapping wall time: streams a sequence at its ground-truth
// poses (keyframes and per-keyframe iterations from the settings, as `rgbds_slam map` does), then
// keeps refining over all keyframes, and at each checkpoint of mapping time renders the every-5
// frames and prints PSNR, SSIM and depth L1 against the dataset (the rendering and metrics are
// not counted as mapping time). Also the runner of the ablations (docs/benchmarks.md): the loss
// terms and the pyramid can be switched off, and all variants are compared at equal mapping time.
//
//   build/bench/rgbds_mapping_curve --dataset DIR --config FILE [--checkpoints 30,60,120]
//       [--no-depth] [--no-semantic] [--no-pyramid] [--frames N] [--threads T]
//       [--final-iterations N]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/eval/semantic_metrics.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/undistortion.h"

namespace rgbds {
namespace {

struct Arguments {
  std::string dataset_dir;
  std::string config;
  std::vector<double> checkpoints{30.0, 60.0, 120.0};
  bool no_depth = false;
  bool no_semantic = false;
  bool no_pyramid = false;
  std::size_t frames = 0;
  int threads = 0;
  int every = 5;  // evaluation protocol every-N
  // >= 0: ignore the checkpoints and evaluate once, after the stream and this many more
  // iterations (an equal-iteration comparison, independent of the machine's load).
  int final_iterations = -1;
};

struct Scores {
  double psnr_db = 0.0, ssim = 0.0, depth_l1_cm = 0.0;
  double miou = std::nan("");  // NaN without semantic labels
  std::size_t frames = 0;
};

// With a distorting camera the mapper lives in its undistorted pinhole twin: the ground truth is
// undistorted and the pixels outside the undistorted image are left out, as `rgbds_slam eval`
// does; with exposure compensation a render is shown with the nearest keyframe's exposure.
Scores Evaluate(GaussianMapper& mapper, const Dataset& dataset, std::size_t frames, int every,
                const std::vector<std::pair<std::uint32_t, std::size_t>>& keyframe_frames) {
  Scores scores;
  RenderOutput render;
  std::optional<Undistorter> undistorter;
  if (mapper.undistorts()) undistorter.emplace(dataset.camera());
  const cv::Mat mask = undistorter ? undistorter->mask() : cv::Mat();
  // Rendered semantic colours are decoded by the nearest colour of the palette's classes, as
  // `rgbds_slam eval` does.
  const SemanticPalette& palette = dataset.palette();
  std::vector<int> candidates;
  for (int id = 0; id < palette.size(); ++id) candidates.push_back(id);
  ConfusionMatrix confusion(std::max(2, palette.size()));
  bool have_labels = false;
  for (std::size_t index = 0; index < frames; index += static_cast<std::size_t>(every)) {
    FrameData frame = dataset.Load(index);
    if (!frame.T_world_cam) continue;
    if (undistorter) {
      frame.rgb = undistorter->Colour(frame.rgb);
      frame.depth = undistorter->Nearest(frame.depth);
      if (!frame.semantic_ids.empty())
        frame.semantic_ids = undistorter->Nearest(frame.semantic_ids);
    }
    mapper.Render(mapper.camera(), *frame.T_world_cam, &render);
    mapper.ApplyNearestExposure(keyframe_frames, index, &render);
    if (!frame.semantic_ids.empty() && palette.size() > 1) {
      const SemanticDecoding decoded =
          DecodeSemanticColours(ToRgb8(render.semantic), palette, candidates, 255.0);
      confusion.Accumulate(frame.semantic_ids, decoded.class_ids);
      have_labels = true;
    }
    const cv::Mat rgb = ToRgb8(render.rgb);
    scores.psnr_db += ComputePsnr(rgb, frame.rgb, mask).psnr_db;
    scores.ssim += ComputeSsim(rgb, frame.rgb, SsimOptions{}, mask);
    scores.depth_l1_cm += ComputeDepthL1(NormalisedDepthMetres(render), frame.depth).masked_l1_cm;
    ++scores.frames;
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, scores.frames));
  scores.psnr_db /= n;
  scores.ssim /= n;
  scores.depth_l1_cm /= n;
  if (have_labels) scores.miou = ComputeSemanticScores(confusion).mean_iou;
  return scores;
}

int Run(const Arguments& arguments) {
  const Settings settings = LoadSettings(arguments.config);
  DatasetOpenOptions open_options;
  open_options.settings = &settings;
  const std::unique_ptr<Dataset> dataset = OpenDataset(arguments.dataset_dir, open_options);
  GaussianMapperOptions options = GaussianMapperOptions::FromSettings(settings.gaussian);
  options.threads = arguments.threads;
  if (arguments.no_depth) options.loss.use_depth = false;
  if (arguments.no_semantic || !dataset->has_semantics()) options.loss.use_semantic = false;
  if (arguments.no_pyramid) options.schedule.coarse_uses_per_level = 0;
  const std::size_t frames =
      arguments.frames > 0 ? std::min(arguments.frames, dataset->size()) : dataset->size();
  const int keyframe_every = std::max(1, settings.gaussian.keyframe_every);
  std::printf("variant: depth %s, semantic %s, pyramid %s; %zu frames, keyframe every %d\n",
              options.loss.use_depth ? "on" : "off", options.loss.use_semantic ? "on" : "off",
              options.schedule.coarse_uses_per_level > 0 ? "on" : "off", frames, keyframe_every);
  std::printf("%10s %10s %10s %10s %8s %9s %9s %8s\n", "mapping_s", "iterations", "gaussians",
              "keyframes", "PSNR_dB", "SSIM", "depth_cm", "mIoU");

  GaussianMapper mapper(dataset->camera(), options);
  std::vector<double> checkpoints = arguments.checkpoints;
  std::sort(checkpoints.begin(), checkpoints.end());
  std::size_t next = 0;
  std::vector<std::pair<std::uint32_t, std::size_t>> keyframe_frames;  // id = frame index
  auto report_due = [&]() {
    while (next < checkpoints.size() && mapper.stats().training_seconds >= checkpoints[next]) {
      const GaussianMapperStats stats = mapper.stats();
      const Scores scores = Evaluate(mapper, *dataset, frames, arguments.every, keyframe_frames);
      std::printf("%10.1f %10lld %10zu %10zu %8.2f %9.4f %9.3f %8.4f\n", stats.training_seconds,
                  stats.iterations, stats.gaussians, stats.keyframes, scores.psnr_db, scores.ssim,
                  scores.depth_l1_cm, scores.miou);
      std::fflush(stdout);
      ++next;
    }
  };
  for (std::size_t index = 0; index < frames; index += static_cast<std::size_t>(keyframe_every)) {
    const FrameData frame = dataset->Load(index);
    if (!frame.T_world_cam) continue;
    keyframe_frames.emplace_back(static_cast<std::uint32_t>(index), index);
    mapper.AddKeyframe(static_cast<std::uint32_t>(index), *frame.T_world_cam,
                       ImagePyramidInput{frame.rgb, frame.depth,
                                         options.loss.use_semantic ? frame.semantic_rgb : cv::Mat(),
                                         frame.semantic_ids});
    for (int k = 0; k < settings.gaussian.iterations_per_keyframe; ++k) {
      mapper.Step();
      if (arguments.final_iterations < 0) report_due();
    }
  }
  std::printf("# stream mapped after %.1f s of mapping (%lld iterations)\n",
              mapper.stats().training_seconds, mapper.stats().iterations);
  if (arguments.final_iterations >= 0) {
    mapper.Train(arguments.final_iterations);
    checkpoints.assign(1, 0.0);
    next = 0;
    report_due();
  } else {
    while (next < checkpoints.size()) {
      mapper.Step();
      report_due();
    }
  }
  const GaussianMapperStats stats = mapper.stats();
  std::printf("# seeded %zu, cloned %zu, split %zu, pruned %zu (%zu by contribution)\n",
              stats.seeded, stats.cloned, stats.split, stats.pruned, stats.pruned_contribution);
  return 0;
}

}  // namespace
}  // namespace rgbds

int main(int argc, char** argv) {
  rgbds::Arguments arguments;
  CLI::App app{"PSNR of Gaussian mapping at ground-truth poses against mapping wall time"};
  app.add_option("--dataset", arguments.dataset_dir, "Dataset folder")->required();
  app.add_option("--config", arguments.config, "Settings file")->required();
  app.add_option("--checkpoints", arguments.checkpoints, "Mapping seconds to evaluate at")
      ->delimiter(',');
  app.add_flag("--no-depth", arguments.no_depth, "Without the depth loss");
  app.add_flag("--no-semantic", arguments.no_semantic, "Without the semantic loss");
  app.add_flag("--no-pyramid", arguments.no_pyramid, "Every iteration at full resolution");
  app.add_option("--frames", arguments.frames, "First N frames (0 = all)");
  app.add_option("--threads", arguments.threads, "Mapper threads (0 = all cores)");
  app.add_option("--final-iterations", arguments.final_iterations,
                 "Evaluate once, after the stream and N more iterations (instead of checkpoints)");
  app.add_option("--every", arguments.every, "Evaluate every N-th frame")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    return rgbds::Run(arguments);
  } catch (const rgbds::Error& error) {
    std::fprintf(stderr, "rgbds_mapping_curve: error: %s\n", error.what());
    return 1;
  }
}

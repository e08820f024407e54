#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "rgbds/eval/run_folder.h"
#include "rgbds/eval/trajectory_evaluation.h"
#include "rgbds/io/dataset.h"

namespace rgbds {

struct HtmlReportOptions {
  // Frames in the image grid (rendered vs ground-truth RGB, depth and semantics), evenly spaced
  // over the frames that have renders; 0 = no grid.
  std::size_t max_image_frames = 6;
  // Images wider than this are downscaled to it (pixels).
  int max_image_width = 320;
  // Page title; empty = "RGBDS-SLAM run <run folder name>".
  std::string title;
  // Stored value per metre of renders/depth_N.png (the settings' RGBD.DepthMapFactor).
  double png_depth_factor = 1000.0;
  // Association and alignment of the trajectory plots: the evaluation's own, so that the plotted
  // errors are the ATE of metrics.json.
  TrajectoryEvaluationOptions trajectory;

  // Throws rgbds::Error naming the field for a value out of range.
  void Check() const;
};

// The report of a run as one self-contained HTML page: no network access (inline CSS, inline SVG
// plots, images as base64 PNG data URIs, no script). It shows
//   * the figures of `metrics` (what EvaluateRun gives and metrics.json holds: ATE, RPE, per
//     protocol PSNR / SSIM / LPIPS / depth L1 / mIoU, timing), "n/a" where absent;
//   * the trajectory seen from above (the two axes along which the ground truth extends most),
//     the estimate aligned to the ground truth as the evaluation aligns it, and the per-frame
//     translation error;
//   * tracking time per frame, mapping iterations per second and the Gaussian count over time
//     (timing.json's tracking_ms and mapping_timeline);
//   * rendered vs ground-truth RGB, depth (one colour scale per frame for both) and semantics.
// What is missing (no ground truth, renders or timing, an empty `metrics`) is said on the page.
// Every text is HTML-escaped. Throws rgbds::Error for invalid options, a metrics figure that is
// neither a number nor null (naming metrics.json and the key) and an unreadable render or frame.
std::string BuildHtmlReport(const RunFolder& run, const Dataset& dataset,
                            const nlohmann::json& metrics, const HtmlReportOptions& options = {});

// BuildHtmlReport written to `out_file` through a temporary file and a rename.
void WriteHtmlReport(const RunFolder& run, const Dataset& dataset, const nlohmann::json& metrics,
                     const HtmlReportOptions& options, const std::filesystem::path& out_file);

}  // namespace rgbds

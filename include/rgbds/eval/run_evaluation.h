#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rgbds/eval/evaluation_protocol.h"
#include "rgbds/eval/run_folder.h"
#include "rgbds/eval/trajectory_evaluation.h"
#include "rgbds/io/dataset.h"

namespace rgbds {

struct RunEvaluationOptions {
  // Association, alignment and RPE settings (Eval.* keys).
  TrajectoryEvaluationOptions trajectory;
  // Image-metric protocols, each reported under its name (default: every-5 and non-keyframes).
  std::vector<EvaluationProtocol> protocols = {EvaluationProtocol::Parse("every-5"),
                                               EvaluationProtocol::Parse("non-keyframes")};
  // ONNX LPIPS model; empty = LPIPS reported as null with the reason.
  std::filesystem::path lpips_model;
  // Stored value per metre of renders/depth_N.png (the settings' RGBD.DepthMapFactor, as
  // `rgbds_slam render` writes them); float EXR/TIFF renders need none.
  double png_depth_factor = 1000.0;
  // Keyframes (keyframes.txt) are matched to sequence frames by timestamp within this many s.
  double keyframe_time_tolerance = 1e-3;

  void Check() const;
};

struct RunEvaluation {
  // Everything, as written to metrics.json: the version, the dataset, the trajectory figures
  // (ATE in cm, RPE in cm and degrees), the timing figures, and per protocol the frame list and
  // the image, depth and semantic figures. Numbers that do not exist (no renders, no LPIPS model,
  // identical images' infinite PSNR) are null, with a reason beside them.
  nlohmann::json metrics;
  // Findings the user should see (missing renders, unknown semantic colours, unmatched
  // keyframes); also listed in metrics["warnings"].
  std::vector<std::string> warnings;
};

// Evaluates a run folder against a dataset. Image metrics are computed on the renders found in
// RUN/renders/ (skipped with a note when the folder is absent). Throws rgbds::Error for invalid
// trajectories, too few associated poses, renders of the wrong size and an unusable LPIPS model.
RunEvaluation EvaluateRun(const RunFolder& run, const Dataset& dataset,
                          const RunEvaluationOptions& options = {});

// metrics.json written through a temporary file and a rename, so that an interrupted write never
// leaves a truncated file (or destroys an earlier one).
void WriteMetricsJson(const std::filesystem::path& path, const nlohmann::json& metrics);

}  // namespace rgbds

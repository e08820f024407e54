#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.h"
#include "rgbds/eval/html_report.h"

namespace rgbds::app {
namespace {

std::string Figure(const nlohmann::json& value, const char* format = "{:.4f}") {
  if (value.is_null()) return "n/a";
  return fmt::format(fmt::runtime(format), value.get<double>());
}

void PrintStatistics(const std::string& label, const nlohmann::json& stats) {
  fmt::print("  {:<24} rmse {}  mean {}  median {}  std {}  min {}  max {}\n", label,
             Figure(stats["rmse"]), Figure(stats["mean"]), Figure(stats["median"]),
             Figure(stats["std"]), Figure(stats["min"]), Figure(stats["max"]));
}

void PrintSummary(const nlohmann::json& metrics) {
  const nlohmann::json& trajectory = metrics["trajectory"];
  fmt::print(
      "trajectory: {} of {} poses associated with {} reference poses (|dt| < {} s), {} "
      "alignment",
      trajectory["associated_poses"].get<std::size_t>(),
      trajectory["estimated_poses"].get<std::size_t>(),
      trajectory["reference_poses"].get<std::size_t>(),
      trajectory["max_time_difference_s"].get<double>(),
      trajectory["alignment"].get<std::string>());
  if (trajectory["alignment"] == "sim3") {
    fmt::print(" (scale {:.6f})", trajectory["alignment_scale"].get<double>());
  }
  fmt::print("\n");
  PrintStatistics("ATE (cm)", trajectory["ate_cm"]);
  for (const char* key : {"rpe_frames", "rpe_distance"}) {
    const nlohmann::json& rpe = trajectory[key];
    if (rpe.is_null()) continue;
    const std::string delta = fmt::format("{}{}", rpe["delta"].get<double>(),
                                          rpe["delta_unit"] == "m" ? " m" : " frame(s)");
    PrintStatistics("RPE " + delta + " (cm)", rpe["translation_cm"]);
    PrintStatistics("RPE " + delta + " (deg)", rpe["rotation_deg"]);
  }
  if (!metrics["timing"].is_null()) {
    const nlohmann::json& timing = metrics["timing"];
    fmt::print("timing: tracking {} ms median, {} ms p95, {} FPS; mapping {} it/s, {} FPS\n",
               Figure(timing["tracking_ms_median"], "{:.2f}"),
               Figure(timing["tracking_ms_p95"], "{:.2f}"),
               Figure(timing["tracking_fps"], "{:.2f}"),
               Figure(timing["mapping_iterations_per_second"], "{:.1f}"),
               Figure(timing["mapping_fps"], "{:.2f}"));
  }
  if (metrics["images"].is_null()) {
    fmt::print("images: {}\n", metrics["images_note"].get<std::string>());
  } else {
    fmt::print("{:<15} {:>7} {:>9} {:>9} {:>7} {:>7} {:>7} {:>9} {:>7} {:>7}\n", "images", "frames",
               "PSNR dB", "PSNR(d)", "SSIM", "SSIM3dgs", "LPIPS", "depth cm", "mIoU", "acc");
    for (const auto& [name, protocol] : metrics["images"].items()) {
      if (protocol.contains("note")) {
        fmt::print("{:<15} {}\n", name, protocol["note"].get<std::string>());
        continue;
      }
      const nlohmann::json& semantic = protocol["semantic"];
      fmt::print(
          "{:<15} {:>7} {:>9} {:>9} {:>7} {:>7} {:>7} {:>9} {:>7} {:>7}\n", name,
          protocol["rendered_frames"].get<std::size_t>(), Figure(protocol["psnr_db"], "{:.2f}"),
          Figure(protocol["psnr_valid_depth_db"], "{:.2f}"), Figure(protocol["ssim"]),
          Figure(protocol["ssim_3dgs"]), Figure(protocol["lpips"]), Figure(protocol["depth_l1_cm"]),
          semantic.is_null() ? "n/a" : Figure(semantic["miou"]),
          semantic.is_null() ? "n/a" : Figure(semantic["pixel_accuracy"]));
    }
  }
  for (const nlohmann::json& warning : metrics["warnings"]) {
    fmt::print("warning: {}\n", warning.get<std::string>());
  }
}

}  // namespace

void EvaluationArguments::AddTo(CLI::App& command) {
  command.add_option("--protocol", protocols,
                     "Frames for image metrics: every-N, all, keyframes, non-keyframes; repeat "
                     "for several (default: Eval.protocol, else every-5 and non-keyframes)");
  command.add_option("--lpips-model", lpips_model,
                     "ONNX LPIPS model (two 1x3xHxW inputs in [-1, 1]); default Eval.lpipsModel");
  command.add_option("--alignment", alignment,
                     "Trajectory alignment: se3, sim3 or none (default: Eval.alignment, se3)");
}

RunEvaluationOptions EvaluationArguments::Options(const std::optional<Settings>& settings) const {
  const EvalOptions eval_settings = settings ? settings->eval : EvalOptions{};
  RunEvaluationOptions options;
  options.trajectory.max_time_difference = eval_settings.max_time_difference;
  options.trajectory.alignment =
      ParseAlignmentKind(alignment.empty() ? eval_settings.alignment : alignment);
  options.trajectory.rpe_frame_delta = static_cast<std::size_t>(eval_settings.rpe_frame_delta);
  options.trajectory.rpe_distance_delta = eval_settings.rpe_distance_delta;
  options.trajectory.rpe_all_pairs = eval_settings.rpe_all_pairs;
  if (settings) options.png_depth_factor = settings->rgbd.depth_map_factor;
  std::vector<std::string> protocol_names = protocols;
  if (protocol_names.empty() && !eval_settings.protocol.empty()) {
    protocol_names.push_back(eval_settings.protocol);
  }
  if (!protocol_names.empty()) {
    options.protocols.clear();
    for (const std::string& name : protocol_names) {
      options.protocols.push_back(EvaluationProtocol::Parse(name));
    }
  }
  if (!lpips_model.empty()) {
    options.lpips_model = lpips_model;
  } else if (!eval_settings.lpips_model.empty()) {
    const std::filesystem::path model = eval_settings.lpips_model;
    options.lpips_model = model.is_absolute() ? model : settings->source.parent_path() / model;
  }
  return options;
}

nlohmann::json EvaluateAndPrint(const RunFolder& run, const Dataset& dataset,
                                const RunEvaluationOptions& options, const nlohmann::json& extra) {
  RunEvaluation evaluation = EvaluateRun(run, dataset, options);
  if (extra.is_object()) evaluation.metrics.update(extra);
  const std::filesystem::path metrics_path = run.root() / "metrics.json";
  WriteMetricsJson(metrics_path, evaluation.metrics);
  PrintSummary(evaluation.metrics);
  fmt::print("wrote {}\n", metrics_path.string());
  HtmlReportOptions report;
  report.png_depth_factor = options.png_depth_factor;
  report.trajectory = options.trajectory;
  const std::filesystem::path report_path = run.root() / "report.html";
  WriteHtmlReport(run, dataset, evaluation.metrics, report, report_path);
  fmt::print("wrote {}\n", report_path.string());
  return evaluation.metrics;
}

}  // namespace rgbds::app

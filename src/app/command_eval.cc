#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "rgbds/core/error.h"
#include "rgbds/eval/trajectory_metrics.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds::app {
namespace {

nlohmann::json ToJson(const ErrorStatistics& stats, double unit) {
  return {{"count", stats.count},          {"rmse", stats.rmse * unit}, {"mean", stats.mean * unit},
          {"median", stats.median * unit}, {"std", stats.std * unit},   {"min", stats.min * unit},
          {"max", stats.max * unit}};
}

// Writes `text` to `path` through a temporary file and a rename, so that an interrupted write never
// leaves a truncated metrics file behind.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path temporary = path.string() + ".tmp";
  {
    std::ofstream file(temporary);
    RGBDS_CHECK(static_cast<bool>(file), "{}: cannot write (expected a writable run folder)",
                temporary.string());
    file << text;
    file.flush();
    RGBDS_CHECK(static_cast<bool>(file), "{}: write failed (disk full?)", temporary.string());
  }
  std::filesystem::rename(temporary, path);
}

}  // namespace

Action RegisterEvalCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "eval", "Evaluate a run folder against the dataset's ground truth (writes metrics.json)");
  auto run_dir = std::make_shared<std::string>();
  auto arguments = std::make_shared<DatasetArguments>();
  command->add_option("--run", *run_dir, "Run folder holding trajectory.txt")->required();
  arguments->AddTo(*command);
  return [run_dir, arguments]() {
    const std::filesystem::path run(*run_dir);
    const std::filesystem::path trajectory_path = run / "trajectory.txt";
    RGBDS_CHECK(std::filesystem::is_regular_file(trajectory_path),
                "{}: no trajectory file (expected the TUM-format trajectory of the run)",
                trajectory_path.string());
    std::optional<Settings> settings;
    const std::unique_ptr<Dataset> dataset = arguments->Open(&settings);
    const double max_difference =
        settings ? settings->eval.max_time_difference : EvalOptions{}.max_time_difference;

    const Trajectory estimate = ReadTumTrajectory(trajectory_path);
    const Trajectory ground_truth = GroundTruthTrajectory(*dataset);
    RGBDS_CHECK(!ground_truth.empty(),
                "{}: the dataset has no ground-truth poses to evaluate against",
                dataset->root().string());
    const Association association = AssociateByTimestamp(estimate, ground_truth, max_difference);
    const AbsoluteTrajectoryError ate =
        ComputeAbsoluteTrajectoryError(estimate, ground_truth, association);

    constexpr double kCentimetres = 100.0;
    nlohmann::json metrics;
    metrics["version"] = "0.1.0";
    metrics["dataset"] = dataset->root().string();
    metrics["layout"] = LayoutName(dataset->layout());
    metrics["trajectory"] = {{"estimated_poses", estimate.size()},
                             {"ground_truth_poses", ground_truth.size()},
                             {"associated_poses", ate.associated},
                             {"max_time_difference_s", max_difference},
                             {"alignment", "SE(3) Umeyama on positions, no scale"},
                             {"ate_cm", ToJson(ate.translation, kCentimetres)}};
    WriteFileAtomically(run / "metrics.json", metrics.dump(2) + "\n");

    fmt::print("ATE (cm, {} of {} poses associated, SE(3)-aligned)\n", ate.associated,
               estimate.size());
    fmt::print("  rmse {:.4f}  mean {:.4f}  median {:.4f}  std {:.4f}  min {:.4f}  max {:.4f}\n",
               ate.translation.rmse * kCentimetres, ate.translation.mean * kCentimetres,
               ate.translation.median * kCentimetres, ate.translation.std * kCentimetres,
               ate.translation.min * kCentimetres, ate.translation.max * kCentimetres);
    fmt::print("wrote {}\n", (run / "metrics.json").string());
    return 0;
  };
}

}  // namespace rgbds::app

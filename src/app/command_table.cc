// `rgbds_slam table`: the metrics.json of several run folders as one Markdown table (the paper's
// tables: one row per sequence).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"

namespace rgbds::app {
namespace {

struct TableArguments {
  std::vector<std::string> runs;
  std::string protocol;  // empty: the first protocol of each run
  std::string out;       // empty: stdout
};

nlohmann::json ReadMetrics(const std::filesystem::path& run) {
  const std::filesystem::path path = run / "metrics.json";
  std::ifstream file(path);
  RGBDS_CHECK(file.good(), "run folder {} has no readable metrics.json, expected an evaluated run",
              run.string());
  try {
    return nlohmann::json::parse(file);
  } catch (const nlohmann::json::exception& error) {
    throw Error(fmt::format("{} is not valid JSON ({}), expected what `eval` or `run` writes",
                            path.string(), error.what()));
  }
}

// A number at `pointer` of `json`, formatted; "n/a" where it is absent or null.
std::string Cell(const nlohmann::json& json, const std::string& pointer, const char* format) {
  const nlohmann::json::json_pointer at(pointer);
  if (!json.contains(at) || !json.at(at).is_number()) return "n/a";
  return fmt::format(fmt::runtime(format), json.at(at).get<double>());
}

std::string Table(const TableArguments& arguments) {
  std::string table =
      "| run | frames | ATE RMSE (cm) | PSNR (dB) | SSIM | LPIPS | depth L1 (cm) | mIoU (%) | "
      "tracking FPS | mapping it/s |\n"
      "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (const std::string& run : arguments.runs) {
    const nlohmann::json metrics = ReadMetrics(run);
    std::string protocol = arguments.protocol;
    const nlohmann::json images =
        metrics.contains("images") ? metrics["images"] : nlohmann::json(nullptr);
    if (protocol.empty() && images.is_object() && !images.empty()) {
      protocol = images.begin().key();
    }
    RGBDS_CHECK(arguments.protocol.empty() || (images.is_object() && images.contains(protocol)),
                "{}/metrics.json has no image figures for protocol '{}', expected one of its "
                "evaluated protocols",
                run, protocol);
    const std::string image = "/images/" + protocol;
    std::string miou = Cell(metrics, image + "/semantic/miou", "{:.4f}");
    if (miou != "n/a") miou = fmt::format("{:.2f}", std::stod(miou) * 100.0);
    table += fmt::format(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        std::filesystem::path(run).filename().empty()
            ? std::filesystem::path(run).parent_path().filename().string()
            : std::filesystem::path(run).filename().string(),
        Cell(metrics, "/trajectory/estimated_poses", "{:.0f}"),
        Cell(metrics, "/trajectory/ate_cm/rmse", "{:.2f}"),
        Cell(metrics, image + "/psnr_db", "{:.2f}"), Cell(metrics, image + "/ssim", "{:.3f}"),
        Cell(metrics, image + "/lpips", "{:.3f}"), Cell(metrics, image + "/depth_l1_cm", "{:.2f}"),
        miou, Cell(metrics, "/timing/tracking_fps", "{:.1f}"),
        Cell(metrics, "/timing/mapping_iterations_per_second", "{:.1f}"));
  }
  if (!arguments.protocol.empty())
    table += fmt::format("\nImage figures: protocol {}.\n", arguments.protocol);
  return table;
}

}  // namespace

Action RegisterTableCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "table", "Gather the metrics.json of run folders into one Markdown table (a row per run)");
  auto arguments = std::make_shared<TableArguments>();
  command->add_option("runs", arguments->runs, "Run folders holding metrics.json")->required();
  command->add_option("--protocol", arguments->protocol,
                      "Image protocol of the figures (default: each run's first)");
  command->add_option("--out", arguments->out, "Write the table to this file (default: stdout)");
  return [arguments] {
    const std::string table = Table(*arguments);
    if (arguments->out.empty()) {
      fmt::print("{}", table);
    } else {
      WriteFileAtomically(arguments->out, [&table](std::ostream& file) { file << table; });
      fmt::print("wrote {}\n", arguments->out);
    }
    return 0;
  };
}

}  // namespace rgbds::app

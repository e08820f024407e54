#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rgbds/core/settings.h"
#include "rgbds/eval/run_evaluation.h"
#include "rgbds/eval/run_folder.h"
#include "rgbds/gaussian/compute_device.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/io/dataset.h"
#include "rgbds/slam/loop_closer.h"
#include "rgbds/slam/map_point.h"
#include "rgbds/slam/tracker.h"

namespace rgbds::app {

// A subcommand registers its options on `app` and returns the action to run when it is chosen.
// Actions return the process exit status; they may throw rgbds::Error, which main() prints as one
// line with a non-zero status.
using Action = std::function<int()>;

Action RegisterSynthCommand(CLI::App& app);
Action RegisterEvalCommand(CLI::App& app);
Action RegisterInfoCommand(CLI::App& app);
Action RegisterDevicesCommand(CLI::App& app);
Action RegisterRenderCommand(CLI::App& app);
Action RegisterMapCommand(CLI::App& app);
Action RegisterTrackCommand(CLI::App& app);
Action RegisterRunCommand(CLI::App& app);
Action RegisterTableCommand(CLI::App& app);
Action RegisterViewCommand(CLI::App& app);
// `vocab train` / `vocab info`: one action that runs whichever of the two was chosen.
Action RegisterVocabCommand(CLI::App& app);

// Progress of a long phase on stderr: a live "label: unit done/total  details  ~1m20s left"
// counter on a terminal, one line per tenth of the work when stderr is a log (CI, batch
// scripts). `details` (figures such as "keyframes 3  loss 0.12") follow the counter; the time
// left assumes the rate so far, and the last line says how long the phase took.
class ProgressMeter {
 public:
  ProgressMeter(std::string label, std::size_t total, std::string unit = "frame");
  // Prints when `done` changed (and, on a log, when it entered another tenth).
  void Update(std::size_t done, const std::string& details = "");

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::string label_;
  std::string unit_;
  std::size_t total_;
  std::chrono::steady_clock::time_point start_;
  std::size_t last_done_ = kNone;
};
// The pieces of a progress line (tested): "45s", "3m07s", "2h05m"; the time left at the rate so
// far (none before the first unit is done); the whole line.
std::string FormatDuration(double seconds);
// Runs `work` on the calling thread while another thread calls `poll` every `interval`, and
// once more after `work` returned (not after it threw): for progress of a blocking call.
void WithProgressPolling(const std::function<void()>& work, const std::function<void()>& poll,
                         std::chrono::milliseconds interval = std::chrono::milliseconds(500));
std::optional<double> SecondsLeft(double elapsed_seconds, std::size_t done, std::size_t total);
std::string ProgressLine(const std::string& label, const std::string& unit, std::size_t done,
                         std::size_t total, const std::string& details, double elapsed_seconds);

// Dataset selection shared by the commands that read a sequence: --dataset, --config, --layout.
struct DatasetArguments {
  std::string dataset_dir;
  std::string config_path;  // optional settings file
  std::string layout = "auto";

  void AddTo(CLI::App& command, bool dataset_required = true);
  // Loads the settings (when --config was given) into `settings` and opens the dataset.
  std::unique_ptr<Dataset> Open(std::optional<Settings>* settings) const;
};

// Evaluation choices shared by `eval` and `map`: --protocol, --lpips-model, --alignment, each
// overriding the settings' Eval.* key when given.
struct EvaluationArguments {
  std::vector<std::string> protocols;
  std::string lpips_model;
  std::string alignment;

  void AddTo(CLI::App& command);
  // The evaluation options of the settings' Eval.* keys (their defaults without settings) with
  // the overrides applied. Throws rgbds::Error for an unknown protocol or alignment, so a command
  // can check them before it starts any work.
  RunEvaluationOptions Options(const std::optional<Settings>& settings) const;
};

// --device auto|cpu|cuda of the commands that map (run, map).
void AddDeviceOption(CLI::App& command, std::string* device);
// --semantic-ply and --depth-exr of `run` and `map`: the outputs written only on request.
void AddOptionalOutputFlags(CLI::App& command, bool* semantic_ply, bool* depth_exr);
// The --device argument resolved (auto: CUDA where this build has it and a GPU is present) and
// logged. Throws rgbds::Error for an unknown name, or cuda where CUDA cannot be used (the error
// says why), before any work starts.
ComputeDevice ResolveDeviceArgument(const std::string& device);
// "cpu", or "cuda (NVIDIA H100 80GB HBM3 (compute 9.0, 79 GiB))", for logs and metrics.
std::string DeviceDescription(ComputeDevice device);

// Peak resident memory (VmHWM of /proc/self/status) in MiB; std::nullopt where the kernel does
// not report it.
std::optional<double> PeakResidentMegabytes();

// Creates the run folder and its renders/ subfolder and returns the renders folder; what an
// earlier run left there stays until RemoveEarlierRenders. Throws rgbds::Error when the path is a
// file or cannot be created.
std::filesystem::path PrepareOutputFolder(const std::filesystem::path& out_dir);

// Removes the renders an earlier run left in `renders_dir` (evaluation would take them for this
// run's). Called once the sequence is read, so that a run that fails on a bad frame leaves the
// earlier run's renders as they were.
void RemoveEarlierRenders(const std::filesystem::path& renders_dir);

// Evaluates a run folder against the dataset, adds the members of `extra` (an object, e.g. the
// run's status) to the metrics, writes RUN/metrics.json, prints the summary table on stdout and
// writes RUN/report.html; returns the metrics.
nlohmann::json EvaluateAndPrint(const RunFolder& run, const Dataset& dataset,
                                const RunEvaluationOptions& options,
                                const nlohmann::json& extra = nlohmann::json::object());

// tracking_stats.csv: one line per tracked frame (state, features, matches, times).
void WriteFrameStatistics(const std::filesystem::path& path,
                          const std::vector<slam::FrameTrackingStats>& frames);
// The size of every regular file under `folder` in bytes; unreadable entries count 0.
std::uintmax_t FolderBytes(const std::filesystem::path& folder);
// The sparse map as a binary PLY point cloud (x y z and the number of observing keyframes).
void WritePointCloud(const std::filesystem::path& path,
                     const std::vector<std::shared_ptr<slam::MapPoint>>& points);
// The loop-closing section of timing.json: queries, candidates and per loop the correction,
// its lock and solve times and the tracking times of the frames that ran meanwhile.
nlohmann::json LoopReport(const slam::LoopClosingStats& stats,
                          const std::vector<slam::FrameTrackingStats>& frames,
                          double median_frame_ms);

// A copy of the Gaussian map taken while a run goes on (its model and counters), to show later
// what the map was at that moment.
struct GaussianMapSnapshot {
  GaussianModel model;
  GaussianMapperStats stats;
  double seconds = 0.0;  // of the run, when it was taken
};
// The snapshot's section of timing.json: when it was taken, its counters and its mean PSNR (dB,
// 8-bit colour, as `eval`) over the frames of `poses` whose index is a multiple of `every`,
// rendered at those poses against the dataset's colour images. `options` and `camera` are the
// run's mapper's; a camera with distortion or a mapper with exposure compensation give no PSNR
// (the snapshot lacks the undistortion mask and the keyframe exposures) and say so.
nlohmann::json SnapshotReport(const GaussianMapSnapshot& snapshot,
                              const GaussianMapperOptions& options, const PinholeCamera& camera,
                              const Dataset& dataset,
                              const std::vector<std::pair<std::size_t, Pose>>& poses,
                              std::size_t every);

}  // namespace rgbds::app

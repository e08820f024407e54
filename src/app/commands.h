#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "rgbds/core/settings.h"
#include "rgbds/io/dataset.h"

namespace rgbds::app {

// A subcommand registers its options on `app` and returns the action to run when it is chosen.
// Actions return the process exit status; they may throw rgbds::Error, which main() prints as one
// line with a non-zero status.
using Action = std::function<int()>;

Action RegisterSynthCommand(CLI::App& app);
Action RegisterEvalCommand(CLI::App& app);
Action RegisterInfoCommand(CLI::App& app);
Action RegisterRenderCommand(CLI::App& app);

// Progress of a long command on stderr: a live "label: frame done/total" counter on a terminal,
// one line per tenth of the work when stderr is a log (CI, batch scripts).
void PrintProgress(const char* label, std::size_t done, std::size_t total);

// Dataset selection shared by the commands that read a sequence: --dataset, --config, --layout.
struct DatasetArguments {
  std::string dataset_dir;
  std::string config_path;  // optional settings file
  std::string layout = "auto";

  void AddTo(CLI::App& command, bool dataset_required = true);
  // Loads the settings (when --config was given) into `settings` and opens the dataset.
  std::unique_ptr<Dataset> Open(std::optional<Settings>* settings) const;
};

}  // namespace rgbds::app

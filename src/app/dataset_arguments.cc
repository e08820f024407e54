#include <filesystem>

#include "commands.h"
#include "rgbds/core/error.h"

namespace rgbds::app {

void DatasetArguments::AddTo(CLI::App& command, bool dataset_required) {
  CLI::Option* dataset = command.add_option("--dataset", dataset_dir, "Dataset folder");
  if (dataset_required) dataset->required();
  command.add_option("--config", config_path,
                     "Settings file (ORB-SLAM3 YAML + this project's sections); optional for "
                     "layouts that carry their own intrinsics");
  command.add_option("--layout", layout,
                     "Dataset layout: auto, replica-nice, replica-semantic-nerf, replica-sgs, "
                     "scannet, tum, 7scenes (default: the settings' Dataset.layout, else auto)");
}

std::unique_ptr<Dataset> DatasetArguments::Open(std::optional<Settings>* settings) const {
  DatasetOpenOptions options;
  if (!config_path.empty()) {
    *settings = LoadSettings(config_path);
    options.settings = &settings->value();
  }
  std::string layout_name = layout;
  if (layout_name == "auto" && settings->has_value()) layout_name = (*settings)->dataset.layout;
  options.layout = ParseLayout(layout_name);
  return OpenDataset(dataset_dir, options);
}

}  // namespace rgbds::app

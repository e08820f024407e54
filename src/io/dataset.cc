#include "rgbds/io/dataset.h"

#include <array>
#include <utility>

#include "file_sequence_dataset.h"
#include "replica_nice_reader.h"
#include "rgbds/core/error.h"
#include "scannet_reader.h"
#include "semantic_nerf_reader.h"
#include "seven_scenes_reader.h"
#include "sgs_reader.h"
#include "tum_reader.h"

namespace rgbds {
namespace {

constexpr std::array<std::pair<DatasetLayout, const char*>, 7> kLayoutNames = {{
    {DatasetLayout::kAuto, "auto"},
    {DatasetLayout::kReplicaNice, "replica-nice"},
    {DatasetLayout::kReplicaSemanticNerf, "replica-semantic-nerf"},
    {DatasetLayout::kReplicaSgs, "replica-sgs"},
    {DatasetLayout::kScanNet, "scannet"},
    {DatasetLayout::kTum, "tum"},
    {DatasetLayout::kSevenScenes, "7scenes"},
}};

DatasetLayout ChooseLayout(const std::filesystem::path& root, const DatasetOpenOptions& options) {
  if (options.layout != DatasetLayout::kAuto) return options.layout;
  if (options.settings != nullptr) {
    const DatasetLayout from_settings = ParseLayout(options.settings->dataset.layout);
    if (from_settings != DatasetLayout::kAuto) return from_settings;
  }
  return DetectLayout(root);
}

}  // namespace

std::string LayoutName(DatasetLayout layout) {
  for (const auto& [candidate, name] : kLayoutNames) {
    if (candidate == layout) return name;
  }
  ThrowError("unknown dataset layout value {}", static_cast<int>(layout));
}

DatasetLayout ParseLayout(const std::string& name) {
  std::string accepted;
  for (const auto& [layout, layout_name] : kLayoutNames) {
    if (name == layout_name) return layout;
    accepted += (accepted.empty() ? "" : ", ") + std::string(layout_name);
  }
  ThrowError("dataset layout '{}' is unknown, expected one of {}", name, accepted);
}

DatasetLayout DetectLayout(const std::filesystem::path& root) {
  const std::filesystem::path folder = io_internal::DatasetFolder(root);
  // Most specific first: TUM folders also hold rgb/ and depth/ (like Semantic-NeRF), and ScanNet
  // folders also hold depth/.
  if (io_internal::LooksLikeTum(folder)) return DatasetLayout::kTum;
  if (io_internal::LooksLikeScanNet(folder)) return DatasetLayout::kScanNet;
  if (io_internal::LooksLikeSemanticNerf(folder)) return DatasetLayout::kReplicaSemanticNerf;
  if (io_internal::LooksLikeSgs(folder)) return DatasetLayout::kReplicaSgs;
  if (io_internal::LooksLikeReplicaNice(folder)) return DatasetLayout::kReplicaNice;
  if (io_internal::LooksLikeSevenScenes(folder)) return DatasetLayout::kSevenScenes;
  ThrowError(
      "cannot detect the dataset layout of {}: expected rgb.txt + depth.txt or associations.txt "
      "(tum), color/ + depth/ + pose/ (scannet), rgb/ + depth/ (replica-semantic-nerf, also what "
      "`rgbds_slam synth` writes), frames/ + depths/ (replica-sgs), results/ here or in the only "
      "subfolder (replica-nice), or frame-000000.color.png (7scenes); or set Dataset.layout",
      folder.string());
}

std::unique_ptr<Dataset> OpenDataset(const std::filesystem::path& root,
                                     const DatasetOpenOptions& options) {
  const std::filesystem::path folder = io_internal::DatasetFolder(root);
  switch (ChooseLayout(folder, options)) {
    case DatasetLayout::kReplicaNice:
      return io_internal::OpenReplicaNice(folder, options);
    case DatasetLayout::kReplicaSemanticNerf:
      return io_internal::OpenSemanticNerf(folder, options);
    case DatasetLayout::kReplicaSgs:
      return io_internal::OpenSgs(folder, options);
    case DatasetLayout::kScanNet:
      return io_internal::OpenScanNet(folder, options);
    case DatasetLayout::kTum:
      return io_internal::OpenTum(folder, options);
    case DatasetLayout::kSevenScenes:
      return io_internal::OpenSevenScenes(folder, options);
    case DatasetLayout::kAuto:
      break;
  }
  ThrowError("internal error: no reader chosen for dataset {}", folder.string());
}

Trajectory Dataset::ReferenceTrajectory() const { return GroundTruthTrajectory(*this); }

Trajectory GroundTruthTrajectory(const Dataset& dataset) {
  Trajectory trajectory;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    if (dataset.ground_truth(i))
      trajectory.push_back({dataset.timestamp(i), *dataset.ground_truth(i)});
  }
  return trajectory;
}

}  // namespace rgbds

#include "scannet_reader.h"

#include <cmath>
#include <optional>

#include <spdlog/spdlog.h>

#include "file_sequence_dataset.h"
#include "numbered_files.h"
#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "rgbds/io/image_io.h"
#include "rgbds/io/trajectory_io.h"
#include "text_lines.h"

namespace rgbds::io_internal {
namespace {

constexpr const char* kLabelMapName = "scannetv2-labels.combined.tsv";

PinholeCamera ReadDepthIntrinsics(const std::filesystem::path& path, int width, int height) {
  const Eigen::Matrix4d matrix = ReadMatrix4File(path, "ScanNet depth intrinsics (a 4x4 matrix)");
  return PinholeCamera(width, height, matrix(0, 0), matrix(1, 1), matrix(0, 2), matrix(1, 2));
}

std::optional<std::filesystem::path> FindLabelMap(const std::filesystem::path& root,
                                                  const DatasetOpenOptions& options) {
  std::error_code error;
  if (options.settings != nullptr && !options.settings->dataset.scannet_label_map.empty()) {
    std::filesystem::path path = options.settings->dataset.scannet_label_map;
    if (path.is_relative()) path = root / path;
    if (std::filesystem::is_regular_file(path, error)) return path;
    // The release keeps one tsv beside all scans; a settings file names it once for all scenes.
    const std::filesystem::path beside_scans =
        root.parent_path() / options.settings->dataset.scannet_label_map;
    if (std::filesystem::path(options.settings->dataset.scannet_label_map).is_relative() &&
        std::filesystem::is_regular_file(beside_scans, error)) {
      return beside_scans;
    }
    ThrowError(
        "missing ScanNet label map {} (Dataset.scannetLabelMap; relative paths are read "
        "from the dataset folder or its parent)",
        path.string());
  }
  for (const std::filesystem::path& candidate :
       {root / kLabelMapName, root.parent_path() / kLabelMapName}) {
    if (std::filesystem::is_regular_file(candidate, error)) return candidate;
  }
  return std::nullopt;
}

std::size_t ColumnIndex(const TextLine& header, const std::string& name,
                        const std::filesystem::path& path) {
  for (std::size_t i = 0; i < header.fields.size(); ++i) {
    if (header.fields[i] == name) return i;
  }
  ThrowError(
      "{}:{}: the header row has no column '{}', expected ScanNet's label table with "
      "columns 'id' and 'nyu40id'",
      path.string(), header.number, name);
}

// ScanNet id -> NYU40 id; ids the table does not list map to 0 (void).
std::vector<std::uint16_t> ReadLabelMap(const std::filesystem::path& path) {
  const std::vector<TextLine> lines =
      ReadTextLines(path, "ScanNet label table", FieldSeparator::kTab);
  RGBDS_CHECK(!lines.empty(),
              "{}: the file is empty, expected a header row with columns 'id' "
              "and 'nyu40id'",
              path.string());
  const std::size_t id_column = ColumnIndex(lines.front(), "id", path);
  const std::size_t nyu40_column = ColumnIndex(lines.front(), "nyu40id", path);
  std::vector<std::uint16_t> table;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const TextLine& line = lines[i];
    if (line.fields.size() <= std::max(id_column, nyu40_column)) {
      ThrowError("{}:{}: found {} columns, expected at least {}", path.string(), line.number,
                 line.fields.size(), std::max(id_column, nyu40_column) + 1);
    }
    if (line.fields[nyu40_column].empty()) continue;
    const double id = ParseNumber(line.fields[id_column], path, line.number, "a ScanNet id");
    const double nyu40 = ParseNumber(line.fields[nyu40_column], path, line.number, "an NYU40 id");
    RGBDS_CHECK(id >= 0 && id <= 65535 && id == std::floor(id) && nyu40 >= 0 && nyu40 <= 65535 &&
                    nyu40 == std::floor(nyu40),
                "{}:{}: ids {} -> {} are not integers in 0..65535", path.string(), line.number,
                line.fields[id_column], line.fields[nyu40_column]);
    const std::size_t index = static_cast<std::size_t>(id);
    if (table.size() <= index) table.resize(index + 1, 0);
    table[index] = static_cast<std::uint16_t>(nyu40);
  }
  // A table that maps nothing would turn every label into void; such a file is broken.
  RGBDS_CHECK(!table.empty(), "{}: no rows with an nyu40id, expected ScanNet's label table",
              path.string());
  return table;
}

}  // namespace

bool LooksLikeScanNet(const std::filesystem::path& root) {
  std::error_code error;
  return std::filesystem::is_directory(root / "color", error) &&
         std::filesystem::is_directory(root / "depth", error) &&
         std::filesystem::is_directory(root / "pose", error);
}

std::unique_ptr<Dataset> OpenScanNet(const std::filesystem::path& root,
                                     const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kScanNet;
  sequence.root = DatasetFolder(root);
  sequence.resize_colour_to_depth = true;
  RequireFolder(sequence.root / "color", "colour images color/<i>.jpg");
  RequireFolder(sequence.root / "depth", "depth images depth/<i>.png");
  RequireFolder(sequence.root / "pose", "poses pose/<i>.txt");
  std::vector<NumberedStream> streams = {
      {"rgb image", sequence.root / "color", "", {".jpg", ".png"}},
      {"depth image", sequence.root / "depth", "", {".png"}},
      {"pose file", sequence.root / "pose", "", {".txt"}}};
  const NumberedStream label_stream = {
      "semantic image", sequence.root / "label-filt", "", {".png"}};
  sequence.has_semantics = HasNumberedFiles(label_stream);
  if (sequence.has_semantics) streams.push_back(label_stream);
  const NumberedFrames frames = MatchNumberedFiles(streams, Numbering::kAny);
  RGBDS_CHECK(!frames.numbers.empty(),
              "no frames in {}: expected color/0.jpg, depth/0.png and pose/0.txt",
              sequence.root.string());

  const std::filesystem::path intrinsics = sequence.root / "intrinsic" / "intrinsic_depth.txt";
  if (SettingsGiveCamera(options)) {
    sequence.camera = CameraFromSettings(options);
    // ScanNet intrinsics differ per scene; a settings file copied from another scene is the
    // usual mistake, so say so when the scene's own file disagrees.
    if (std::filesystem::is_regular_file(intrinsics)) {
      const PinholeCamera& chosen = sequence.camera.stored;
      const PinholeCamera own = ReadDepthIntrinsics(intrinsics, chosen.width(), chosen.height());
      if (std::abs(own.fx() - chosen.fx()) > 0.005 * own.fx() ||
          std::abs(own.fy() - chosen.fy()) > 0.005 * own.fy() ||
          std::abs(own.cx() - chosen.cx()) > 2.0 || std::abs(own.cy() - chosen.cy()) > 2.0) {
        spdlog::warn(
            "{}: settings camera (fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}) differs from this "
            "scene's {} (fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}); using the settings",
            sequence.root.string(), chosen.fx(), chosen.fy(), chosen.cx(), chosen.cy(),
            intrinsics.string(), own.fx(), own.fy(), own.cx(), own.cy());
      }
    }
  } else {
    const cv::Mat first_depth = ReadImageUnchanged(frames.paths[1].front(), "depth image");
    sequence.camera =
        LayoutCamera(ReadDepthIntrinsics(intrinsics, first_depth.cols, first_depth.rows),
                     kMillimetresPerMetre, intrinsics.string());
  }
  sequence.files_are_rgb = FilesAreRgb(options);

  std::size_t without_pose = 0;
  for (std::size_t i = 0; i < frames.numbers.size(); ++i) {
    sequence.frames.push_back(
        {frames.paths[0][i], frames.paths[1][i], sequence.has_semantics ? frames.paths[3][i] : ""});
    Pose T_world_cam;
    if (ReadMatrixPose(frames.paths[2][i], &T_world_cam)) {
      sequence.ground_truth.emplace_back(T_world_cam);
    } else {
      sequence.ground_truth.emplace_back(std::nullopt);
      ++without_pose;
    }
  }
  if (without_pose > 0) {
    spdlog::info("{}: {} of {} frames have a non-finite pose (ScanNet's 'no ground truth')",
                 sequence.root.string(), without_pose, frames.numbers.size());
  }
  sequence.timestamps = TimestampsFromNumbers(frames.numbers, FramesPerSecond(options));

  if (sequence.has_semantics) {
    const std::optional<std::filesystem::path> label_map = FindLabelMap(sequence.root, options);
    if (label_map) {
      sequence.label_map = ReadLabelMap(*label_map);
    } else {
      spdlog::warn(
          "{}: no {} found (Dataset.scannetLabelMap); semantic ids are raw ScanNet ids, "
          "not NYU40",
          sequence.root.string(), kLabelMapName);
    }
  }
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal

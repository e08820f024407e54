#include "replica_nice_reader.h"

#include <fstream>
#include <vector>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "file_sequence_dataset.h"
#include "numbered_files.h"
#include "rgbds/core/error.h"

namespace rgbds::io_internal {
namespace {

// NICE-SLAM's depth PNGs store metres * 6553.5 (65535 = 10 m).
constexpr double kNiceDepthFactor = 6553.5;

bool IsScene(const std::filesystem::path& folder) {
  std::error_code error;
  return std::filesystem::is_directory(folder / "results", error);
}

std::vector<std::filesystem::path> SceneSubfolders(const std::filesystem::path& root) {
  std::vector<std::filesystem::path> scenes;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(root, error)) {
    if (entry.is_directory(error) && IsScene(entry.path())) scenes.push_back(entry.path());
  }
  std::sort(scenes.begin(), scenes.end());
  return scenes;
}

std::filesystem::path FindScene(const std::filesystem::path& root) {
  if (IsScene(root)) return root;
  const std::vector<std::filesystem::path> scenes = SceneSubfolders(root);
  RGBDS_CHECK(!scenes.empty(),
              "missing folder {} (expected a NICE-SLAM Replica scene with results/, or a folder "
              "holding one such scene)",
              (root / "results").string());
  if (scenes.size() > 1) {
    std::string names;
    for (const auto& scene : scenes)
      names += (names.empty() ? "" : ", ") + scene.filename().string();
    ThrowError("{} holds {} NICE-SLAM Replica scenes ({}), expected one: open a scene folder",
               root.string(), scenes.size(), names);
  }
  return scenes.front();
}

double JsonNumber(const nlohmann::json& camera, const char* key,
                  const std::filesystem::path& path) {
  RGBDS_CHECK(camera.contains(key) && camera.at(key).is_number(),
              "{}: key 'camera.{}' is missing or not a number, expected {{\"camera\": {{\"w\", "
              "\"h\", \"fx\", \"fy\", \"cx\", \"cy\", \"scale\"}}}}",
              path.string(), key);
  return camera.at(key).get<double>();
}

CameraSetup ReadCamParams(const std::filesystem::path& path) {
  std::ifstream stream(path);
  RGBDS_CHECK(stream.good(), "cannot read camera file {}", path.string());
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(stream);
  } catch (const nlohmann::json::exception& exception) {
    ThrowError("{}: invalid JSON ({})", path.string(), exception.what());
  }
  RGBDS_CHECK(json.is_object() && json.contains("camera") && json.at("camera").is_object(),
              "{}: expected an object {{\"camera\": {{...}}}}", path.string());
  const nlohmann::json& camera = json.at("camera");
  const double width = JsonNumber(camera, "w", path);
  const double height = JsonNumber(camera, "h", path);
  RGBDS_CHECK(width == static_cast<int>(width) && height == static_cast<int>(height),
              "{}: image size {}x{} is not an integer size", path.string(), width, height);
  const double scale =
      camera.contains("scale") ? JsonNumber(camera, "scale", path) : kNiceDepthFactor;
  RGBDS_CHECK(scale > 0.0, "{}: key 'camera.scale' is {}, expected a positive depth factor",
              path.string(), scale);
  const double fx = JsonNumber(camera, "fx", path);
  const double fy = JsonNumber(camera, "fy", path);
  const double cx = JsonNumber(camera, "cx", path);
  const double cy = JsonNumber(camera, "cy", path);
  const PinholeCamera pinhole(static_cast<int>(width), static_cast<int>(height), fx, fy, cx, cy);
  return LayoutCamera(pinhole, scale, path.string());
}

CameraSetup ChooseCamera(const std::filesystem::path& scene, const DatasetOpenOptions& options) {
  if (SettingsGiveCamera(options)) return CameraFromSettings(options);
  const std::filesystem::path candidates[] = {scene / "cam_params.json",
                                              scene.parent_path() / "cam_params.json"};
  for (const std::filesystem::path& candidate : candidates) {
    std::error_code error;
    if (std::filesystem::is_regular_file(candidate, error)) return ReadCamParams(candidate);
  }
  ThrowError(
      "missing camera file: neither {} nor {} exists, expected NICE-SLAM's cam_params.json or a "
      "settings file with camera intrinsics",
      candidates[0].string(), candidates[1].string());
}

}  // namespace

bool LooksLikeReplicaNice(const std::filesystem::path& root) {
  return IsScene(root) || SceneSubfolders(root).size() == 1;
}

std::unique_ptr<Dataset> OpenReplicaNice(const std::filesystem::path& root,
                                         const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kReplicaNice;
  sequence.root = FindScene(DatasetFolder(root));
  const std::filesystem::path results = sequence.root / "results";
  const NumberedFrames frames =
      MatchNumberedFiles({{"rgb image", results, "frame", {".jpg", ".png"}},
                          {"depth image", results, "depth", {".png"}}},
                         Numbering::kContiguous);
  RGBDS_CHECK(!frames.numbers.empty(),
              "no frames in {}: expected results/frame000000.jpg and results/depth000000.png",
              results.string());
  if (frames.numbers.front() != 0) {
    spdlog::warn("{}: the first frame is number {}; traj.txt line 1 is used for it",
                 results.string(), frames.numbers.front());
  }
  sequence.camera = ChooseCamera(sequence.root, options);
  sequence.files_are_rgb = FilesAreRgb(options);
  for (std::size_t i = 0; i < frames.numbers.size(); ++i) {
    sequence.frames.push_back({frames.paths[0][i], frames.paths[1][i], {}});
  }
  sequence.timestamps = TimestampsFromPositions(frames.numbers.size(), FramesPerSecond(options));
  sequence.ground_truth = PosesPerFrame(sequence.root / "traj.txt", frames.numbers.size());
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal

#include "sequence_writer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <system_error>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "rgbds/core/error.h"
#include "rgbds/io/image_io.h"

namespace rgbds::synth {

const char kSettingsMarker[] = "# Written by `rgbds_slam synth`";

namespace {

namespace fs = std::filesystem;

struct FrameFolder {
  const char* folder;
  const char* prefix;
};
constexpr std::array<FrameFolder, 3> kFrameFolders = {{
    {"rgb", "rgb_"},
    {"depth", "depth_"},
    {"semantic_class", "semantic_class_"},
}};
constexpr std::array<const char*, 4> kTopLevelFiles = {"settings.yaml", "traj_w_c.txt",
                                                       "groundtruth.txt", "semantic_palette.txt"};

// A YAML real that stays a real when integral (ORB-SLAM3 reads 320.0 and 320 as different types).
std::string FormatReal(double value) {
  std::string text = fmt::format("{}", value);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

bool IsFrameFile(const fs::path& path, const FrameFolder& folder) {
  const std::string name = path.filename().string();
  const std::string prefix = folder.prefix;
  if (name.size() <= prefix.size() + 4 || name.compare(0, prefix.size(), prefix) != 0) return false;
  if (name.compare(name.size() - 4, 4, ".png") != 0) return false;
  const std::string number = name.substr(prefix.size(), name.size() - prefix.size() - 4);
  return std::all_of(number.begin(), number.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool HasMarker(const fs::path& settings_path) {
  std::ifstream file(settings_path);
  std::string line;
  for (int i = 0; i < 3 && std::getline(file, line); ++i) {
    if (line.rfind(kSettingsMarker, 0) == 0) return true;
  }
  return false;
}

// The first entry of `out_dir` that this generator would not have written, or "" when none.
std::string FirstForeignEntry(const fs::path& out_dir) {
  for (const fs::directory_entry& entry : fs::directory_iterator(out_dir)) {
    const std::string name = entry.path().filename().string();
    const auto folder = std::find_if(kFrameFolders.begin(), kFrameFolders.end(),
                                     [&](const FrameFolder& f) { return name == f.folder; });
    if (folder != kFrameFolders.end() && entry.is_directory()) {
      for (const fs::directory_entry& file : fs::directory_iterator(entry.path())) {
        if (!file.is_regular_file() || !IsFrameFile(file.path(), *folder)) {
          return file.path().string();
        }
      }
      continue;
    }
    const bool known_file =
        std::find(kTopLevelFiles.begin(), kTopLevelFiles.end(), name) != kTopLevelFiles.end();
    if (!known_file || !entry.is_regular_file()) return entry.path().string();
  }
  return "";
}

void CreateFolder(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path, error);
  RGBDS_CHECK(!error && fs::is_directory(path), "cannot create output folder {}: {}", path.string(),
              error ? error.message() : "a file of that name exists");
}

}  // namespace

void PrepareOutputFolder(const fs::path& out_dir) {
  std::error_code error;
  const fs::file_status status = fs::status(out_dir, error);
  if (fs::exists(status)) {
    RGBDS_CHECK(fs::is_directory(status), "--out {}: exists and is not a folder", out_dir.string());
    const bool empty = fs::is_empty(out_dir, error);
    RGBDS_CHECK(!error, "--out {}: cannot list the folder: {}", out_dir.string(), error.message());
    if (!empty) {
      RGBDS_CHECK(HasMarker(out_dir / "settings.yaml"),
                  "--out {}: the folder is not empty and is not an earlier `rgbds_slam synth` "
                  "output (no settings.yaml written by it); choose a new or empty folder",
                  out_dir.string());
      const std::string foreign = FirstForeignEntry(out_dir);
      RGBDS_CHECK(foreign.empty(),
                  "--out {}: holds {}, which `rgbds_slam synth` did not write; remove it or "
                  "choose another folder",
                  out_dir.string(), foreign);
      // Everything left is ours: remove it, so a shorter sequence leaves no stale frames behind.
      for (const FrameFolder& folder : kFrameFolders) fs::remove_all(out_dir / folder.folder);
      for (const char* name : kTopLevelFiles) fs::remove(out_dir / name);
    }
  }
  CreateFolder(out_dir);
  for (const FrameFolder& folder : kFrameFolders) CreateFolder(out_dir / folder.folder);
}

std::string SettingsYamlText(const SyntheticOptions& options, const PinholeCamera& camera) {
  // ORB-SLAM3's 1000 features at 640x480, scaled with the image diagonal.
  const double scale =
      std::sqrt(static_cast<double>(camera.width()) * camera.height() / (640.0 * 480.0));
  const int features = std::clamp(static_cast<int>(std::lround(1000.0 * scale)), 200, 4000);
  std::string text;
  text += "%YAML:1.0\n";
  text += fmt::format(
      "{}: synthetic RGB-D + semantic room, seed {}, {} frames, noise {}, {} textures.\n",
      kSettingsMarker, options.seed, options.frames, options.noise ? "on" : "off",
      options.textures);
  text +=
      "# Layout: rgb/rgb_N.png, depth/depth_N.png (millimetres), "
      "semantic_class/semantic_class_N.png, traj_w_c.txt (camera-to-world).\n";
  text += "File.version: \"1.0\"\n";
  text += "Camera.type: \"PinHole\"\n";
  text += fmt::format("Camera1.fx: {}\n", FormatReal(camera.fx()));
  text += fmt::format("Camera1.fy: {}\n", FormatReal(camera.fy()));
  text += fmt::format("Camera1.cx: {}\n", FormatReal(camera.cx()));
  text += fmt::format("Camera1.cy: {}\n", FormatReal(camera.cy()));
  text += fmt::format("Camera.width: {}\n", camera.width());
  text += fmt::format("Camera.height: {}\n", camera.height());
  text += fmt::format("Camera.fps: {}\n", std::lround(options.fps));
  text += "Camera.RGB: 1\n";
  text += "RGBD.DepthMapFactor: 1000.0\n";
  text += "Stereo.ThDepth: 40.0\n";
  text += "Stereo.b: 0.08\n";
  text += fmt::format("ORBextractor.nFeatures: {}\n", features);
  text += "ORBextractor.scaleFactor: 1.2\n";
  text += "ORBextractor.nLevels: 8\n";
  text += "ORBextractor.iniThFAST: 20\n";
  text += "ORBextractor.minThFAST: 7\n";
  text += "Dataset.layout: \"replica-semantic-nerf\"\n";
  // The main job's Gaussian budget (tools/demo.sh runs the full system on this sequence in a few
  // minutes on 2 cores): a seeding grid of every 2nd pixel, every pixel where the texture has
  // detail and every 4th on flat colour, seeds also where the map's colour is wrong, and a
  // shorter final refinement.
  text += "Gaussian.seedStride: 2\n";
  text += "Gaussian.seedDetailStride: 1\n";
  text += "Gaussian.seedFlatContrast: 0.03\n";
  text += "Gaussian.seedColourError: 0.15\n";
  text += "Gaussian.finalIterations: 500\n";
  // A keyframe at least every 15 degrees or 0.4 m, so that the map sees the whole sweep.
  text += "Gaussian.keyframeRotation: 15\n";
  text += "Gaussian.keyframeTranslation: 0.4\n";
  return text;
}

std::string MatrixTrajectoryText(const std::vector<Pose>& poses) {
  std::string text;
  for (const Pose& T_world_cam : poses) {
    const Eigen::Matrix4d& matrix = T_world_cam.matrix();
    for (int row = 0; row < 4; ++row) {
      for (int col = 0; col < 4; ++col) {
        text += fmt::format("{}{}", (row == 0 && col == 0) ? "" : " ", matrix(row, col));
      }
    }
    text += '\n';
  }
  return text;
}

void WriteTextFile(const fs::path& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
  file.close();
  RGBDS_CHECK(file.good(), "cannot write {}", path.string());
}

void WriteFrameImages(const fs::path& out_dir, int index, const cv::Mat& rgb, const cv::Mat& depth,
                      const cv::Mat& class_ids) {
  WriteRgbImage(out_dir / "rgb" / fmt::format("rgb_{}.png", index), rgb);
  // Millimetres, as the Semantic-NeRF layout stores them; 0 stays 0 (missing).
  WriteDepthImage(out_dir / "depth" / fmt::format("depth_{}.png", index), depth, 1000.0);
  WriteLabelImage(out_dir / "semantic_class" / fmt::format("semantic_class_{}.png", index),
                  class_ids);
}

}  // namespace rgbds::synth

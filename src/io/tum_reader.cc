#include "tum_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>

#include <spdlog/spdlog.h>

#include "file_sequence_dataset.h"
#include "pose_parsing.h"
#include "rgbds/core/error.h"
#include "rgbds/io/association.h"
#include "text_lines.h"

namespace rgbds::io_internal {
namespace {

constexpr double kTumDepthFactor = 5000.0;
constexpr const char* kDefaultAssociationFile = "associations.txt";

struct StampedFile {
  double timestamp = 0.0;
  std::filesystem::path path;
};

struct RgbDepthPair {
  StampedFile rgb;
  StampedFile depth;
};

// Tracks that the timestamps of one file strictly increase: unsorted or duplicated entries mean a
// broken list, and would make nearest-timestamp association ambiguous.
class IncreasingTimestamps {
 public:
  explicit IncreasingTimestamps(const std::filesystem::path& path) : path_(path) {}
  void Check(double timestamp, int line) {
    if (previous_line_ > 0 && !(timestamp > previous_)) {
      ThrowError(
          "{}:{}: timestamp {:.6f} is {} the one at line {} ({:.6f}), expected sorted, "
          "unique timestamps",
          path_.string(), line, timestamp, timestamp == previous_ ? "equal to" : "before",
          previous_line_, previous_);
    }
    previous_ = timestamp;
    previous_line_ = line;
  }

 private:
  std::filesystem::path path_;
  double previous_ = 0.0;
  int previous_line_ = 0;
};

std::filesystem::path ListedFile(const std::filesystem::path& root, const std::string& name,
                                 const std::filesystem::path& list, int line) {
  const std::filesystem::path path = root / name;
  std::error_code error;
  RGBDS_CHECK(std::filesystem::is_regular_file(path, error), "{}:{}: listed file {} does not exist",
              list.string(), line, path.string());
  return path;
}

double ParseTimestamp(const std::string& field, const std::filesystem::path& path, int line) {
  const double timestamp = ParseNumber(field, path, line, "a timestamp in seconds");
  RGBDS_CHECK(std::isfinite(timestamp), "{}:{}: timestamp '{}' is not finite", path.string(), line,
              field);
  return timestamp;
}

std::vector<StampedFile> ReadFileList(const std::filesystem::path& root, const char* name) {
  const std::filesystem::path path = root / name;
  std::vector<StampedFile> files;
  IncreasingTimestamps order(path);
  for (const TextLine& line : ReadTextLines(path, "TUM list (timestamp filename)")) {
    RGBDS_CHECK(line.fields.size() == 2, "{}:{}: found {} fields, expected 2 (timestamp filename)",
                path.string(), line.number, line.fields.size());
    const double timestamp = ParseTimestamp(line.fields[0], path, line.number);
    order.Check(timestamp, line.number);
    files.push_back({timestamp, ListedFile(root, line.fields[1], path, line.number)});
  }
  return files;
}

std::vector<RgbDepthPair> ReadAssociationFile(const std::filesystem::path& root,
                                              const std::filesystem::path& path) {
  std::vector<RgbDepthPair> pairs;
  IncreasingTimestamps order(path);
  for (const TextLine& line :
       ReadTextLines(path, "TUM association file (t_rgb rgb t_depth depth)")) {
    RGBDS_CHECK(line.fields.size() >= 4,
                "{}:{}: found {} fields, expected 4 (t_rgb rgb/x.png t_depth depth/x.png)",
                path.string(), line.number, line.fields.size());
    RgbDepthPair pair;
    pair.rgb = {ParseTimestamp(line.fields[0], path, line.number),
                ListedFile(root, line.fields[1], path, line.number)};
    pair.depth = {ParseTimestamp(line.fields[2], path, line.number),
                  ListedFile(root, line.fields[3], path, line.number)};
    order.Check(pair.rgb.timestamp, line.number);
    pairs.push_back(pair);
  }
  return pairs;
}

std::vector<RgbDepthPair> AssociateLists(const std::filesystem::path& root, double max_difference) {
  const std::vector<StampedFile> rgb = ReadFileList(root, "rgb.txt");
  const std::vector<StampedFile> depth = ReadFileList(root, "depth.txt");
  std::vector<double> rgb_times, depth_times;
  for (const StampedFile& file : rgb) rgb_times.push_back(file.timestamp);
  for (const StampedFile& file : depth) depth_times.push_back(file.timestamp);
  std::vector<RgbDepthPair> pairs;
  for (const auto& [rgb_index, depth_index] :
       AssociateTimestamps(rgb_times, depth_times, max_difference)) {
    pairs.push_back({rgb[rgb_index], depth[depth_index]});
  }
  if (pairs.size() < rgb.size()) {
    spdlog::info("{}: {} of {} rgb frames have no depth image within {} s and are dropped",
                 root.string(), rgb.size() - pairs.size(), rgb.size(), max_difference);
  }
  return pairs;
}

std::optional<std::filesystem::path> FindAssociationFile(const std::filesystem::path& root,
                                                         const DatasetOpenOptions& options) {
  std::error_code error;
  if (options.settings != nullptr && !options.settings->dataset.association_file.empty()) {
    std::filesystem::path path = options.settings->dataset.association_file;
    if (path.is_relative()) path = root / path;
    RGBDS_CHECK(std::filesystem::is_regular_file(path, error),
                "missing TUM association file {} (Dataset.associationFile)", path.string());
    return path;
  }
  const std::filesystem::path default_path = root / kDefaultAssociationFile;
  if (std::filesystem::is_regular_file(default_path, error)) return default_path;
  return std::nullopt;
}

struct GroundTruth {
  std::vector<double> timestamps;
  std::vector<Pose> poses;
};

GroundTruth ReadGroundTruth(const std::filesystem::path& path) {
  GroundTruth ground_truth;
  IncreasingTimestamps order(path);
  for (const TextLine& line : ReadTextLines(path, "TUM ground truth")) {
    const StampedPose stamped = ParseTumPose(line, path);
    order.Check(stamped.timestamp, line.number);
    ground_truth.timestamps.push_back(stamped.timestamp);
    ground_truth.poses.push_back(stamped.T_world_cam);
  }
  return ground_truth;
}

// The published intrinsics of the three Freiburg Kinects, chosen from a folder name such as
// rgbd_dataset_freiburg1_rpy or tum_fr1_rpy_250.
std::optional<PinholeCamera> PublishedTumCamera(const std::string& folder_name) {
  std::string name = folder_name;
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  auto names_kinect = [&name](char digit) {
    for (const std::string& key : {std::string("freiburg") + digit, std::string("fr") + digit}) {
      for (std::size_t at = name.find(key); at != std::string::npos; at = name.find(key, at + 1)) {
        const std::size_t end = at + key.size();
        const bool starts_word = at == 0 || !std::isalpha(static_cast<unsigned char>(name[at - 1]));
        const bool ends_number =
            end == name.size() || !std::isdigit(static_cast<unsigned char>(name[end]));
        if (starts_word && ends_number) return true;
      }
    }
    return false;
  };
  if (names_kinect('1')) {
    return PinholeCamera(640, 480, 517.3, 516.5, 318.6, 255.3,
                         {0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  }
  if (names_kinect('2')) {
    return PinholeCamera(640, 480, 520.9, 521.0, 325.1, 249.7,
                         {0.2312, -0.7849, -0.0033, -0.0001, 0.9172});
  }
  if (names_kinect('3')) return PinholeCamera(640, 480, 535.4, 539.2, 320.1, 247.6);
  return std::nullopt;
}

}  // namespace

bool LooksLikeTum(const std::filesystem::path& root) {
  std::error_code error;
  return (std::filesystem::is_regular_file(root / "rgb.txt", error) &&
          std::filesystem::is_regular_file(root / "depth.txt", error)) ||
         std::filesystem::is_regular_file(root / kDefaultAssociationFile, error);
}

std::unique_ptr<Dataset> OpenTum(const std::filesystem::path& root,
                                 const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kTum;
  sequence.root = DatasetFolder(root);
  const double max_difference =
      options.settings != nullptr ? options.settings->dataset.max_time_difference : 0.02;
  RGBDS_CHECK(std::isfinite(max_difference) && max_difference > 0.0,
              "Dataset.maxTimeDifference is {}, expected a positive time in seconds",
              max_difference);

  if (SettingsGiveCamera(options)) {
    sequence.camera = CameraFromSettings(options);
  } else {
    const std::optional<PinholeCamera> published =
        PublishedTumCamera(sequence.root.filename().string());
    RGBDS_CHECK(published.has_value(),
                "cannot tell which TUM camera recorded {}: the folder name contains none of "
                "freiburg1/2/3 or fr1/fr2/fr3; give a settings file with the camera intrinsics "
                "(e.g. config/tum/fr1.yaml)",
                sequence.root.string());
    sequence.camera = LayoutCamera(*published, kTumDepthFactor,
                                   "the published TUM intrinsics for the folder name");
  }
  sequence.files_are_rgb = FilesAreRgb(options);

  const std::optional<std::filesystem::path> association_file =
      FindAssociationFile(sequence.root, options);
  const std::vector<RgbDepthPair> pairs =
      association_file ? ReadAssociationFile(sequence.root, *association_file)
                       : AssociateLists(sequence.root, max_difference);
  RGBDS_CHECK(!pairs.empty(), "no frames in {}: {}", sequence.root.string(),
              association_file ? association_file->string() + " lists no rgb/depth pairs"
                               : std::string("no rgb.txt entry has a depth.txt entry within " +
                                             fmt::format("{} s", max_difference)));

  const std::filesystem::path ground_truth_path = sequence.root / "groundtruth.txt";
  std::error_code error;
  GroundTruth ground_truth;
  if (std::filesystem::is_regular_file(ground_truth_path, error)) {
    ground_truth = ReadGroundTruth(ground_truth_path);
  } else {
    spdlog::info("{}: no groundtruth.txt; frames have no ground truth", sequence.root.string());
  }
  std::size_t without_ground_truth = 0;
  for (const RgbDepthPair& pair : pairs) {
    sequence.frames.push_back({pair.rgb.path, pair.depth.path, {}});
    sequence.timestamps.push_back(pair.rgb.timestamp);
    const std::optional<std::size_t> nearest =
        NearestTimestamp(ground_truth.timestamps, pair.rgb.timestamp, max_difference);
    if (nearest) {
      sequence.ground_truth.emplace_back(ground_truth.poses[*nearest]);
    } else {
      sequence.ground_truth.emplace_back(std::nullopt);
      ++without_ground_truth;
    }
  }
  if (without_ground_truth > 0 && !ground_truth.timestamps.empty()) {
    spdlog::info("{}: {} of {} frames have no ground-truth pose within {} s",
                 sequence.root.string(), without_ground_truth, pairs.size(), max_difference);
  }
  // Evaluation associates the estimate with every motion-capture pose, as evaluate_ate.py does.
  for (std::size_t k = 0; k < ground_truth.timestamps.size(); ++k) {
    sequence.reference_trajectory.push_back({ground_truth.timestamps[k], ground_truth.poses[k]});
  }
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal

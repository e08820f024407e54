#include "file_sequence_dataset.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/io/image_io.h"

namespace rgbds::io_internal {
namespace {

std::string SizeText(const cv::Size& size) { return fmt::format("{}x{}", size.width, size.height); }

void CheckDepthSize(const CameraSetup& camera, const std::filesystem::path& path,
                    const cv::Size& size) {
  RGBDS_CHECK(size.width == camera.stored.width() && size.height == camera.stored.height(),
              "depth image {} is {}, expected {}x{} (the camera from {})", path.string(),
              SizeText(size), camera.stored.width(), camera.stored.height(), camera.source);
}

class FileSequenceDataset final : public Dataset {
 public:
  explicit FileSequenceDataset(FileSequence sequence) : sequence_(std::move(sequence)) {
    // The base class holds what the interface exposes; sequence_ keeps what only Load() needs.
    root_ = sequence_.root;
    camera_ = sequence_.camera.output;
    timestamps_ = std::move(sequence_.timestamps);
    ground_truth_ = std::move(sequence_.ground_truth);
    has_semantics_ = sequence_.has_semantics;
    palette_ = std::move(sequence_.palette);
  }

  DatasetLayout layout() const override { return sequence_.layout; }

  Trajectory ReferenceTrajectory() const override {
    if (sequence_.reference_trajectory.empty()) return Dataset::ReferenceTrajectory();
    return sequence_.reference_trajectory;
  }

  FrameData Load(std::size_t index) const override {
    RGBDS_CHECK(index < size(), "frame index {} is out of range: dataset {} has {} frames", index,
                root_.string(), size());
    const FrameFiles& files = sequence_.frames[index];
    FrameData frame;
    frame.index = index;
    frame.timestamp = timestamps_[index];
    frame.T_world_cam = ground_truth_[index];

    frame.depth =
        ReadDepthImage(files.depth, sequence_.camera.depth_factor, sequence_.invalid_depth);
    const cv::Size stored_size = frame.depth.size();
    frame.rgb = ReadRgbImage(files.rgb, sequence_.files_are_rgb);
    if (sequence_.resize_colour_to_depth && frame.rgb.size() != stored_size) {
      cv::resize(frame.rgb, frame.rgb, stored_size, 0, 0, cv::INTER_AREA);
    }
    // The depth image is checked against the camera first, so that a mismatch names the image
    // that differs from the camera.
    CheckDepthSize(sequence_.camera, files.depth, stored_size);
    RGBDS_CHECK(frame.rgb.size() == stored_size,
                "rgb image {} is {}, expected {} like depth image {}", files.rgb.string(),
                SizeText(frame.rgb.size()), SizeText(stored_size), files.depth.string());

    if (!files.semantic.empty()) {
      frame.semantic_ids = ReadLabelImage(files.semantic);
      if (sequence_.resize_colour_to_depth && frame.semantic_ids.size() != stored_size) {
        cv::resize(frame.semantic_ids, frame.semantic_ids, stored_size, 0, 0, cv::INTER_NEAREST);
      }
      RGBDS_CHECK(frame.semantic_ids.size() == stored_size,
                  "semantic image {} is {}, expected {} like depth image {}",
                  files.semantic.string(), SizeText(frame.semantic_ids.size()),
                  SizeText(stored_size), files.depth.string());
      if (!sequence_.label_map.empty()) MapLabels(&frame.semantic_ids);
      CheckClassIds(frame.semantic_ids, files.semantic);
    }

    const cv::Size output_size(camera_.width(), camera_.height());
    if (output_size != stored_size) {
      // Area averaging for colour; nearest for depth and ids, which must not be blended across
      // object boundaries.
      cv::resize(frame.rgb, frame.rgb, output_size, 0, 0, cv::INTER_AREA);
      cv::resize(frame.depth, frame.depth, output_size, 0, 0, cv::INTER_NEAREST);
      if (!frame.semantic_ids.empty()) {
        cv::resize(frame.semantic_ids, frame.semantic_ids, output_size, 0, 0, cv::INTER_NEAREST);
      }
    }
    if (!frame.semantic_ids.empty()) frame.semantic_rgb = palette_.Colorize(frame.semantic_ids);
    return frame;
  }

 private:
  void MapLabels(cv::Mat* ids) const {
    const std::vector<std::uint16_t>& table = sequence_.label_map;
    for (int row = 0; row < ids->rows; ++row) {
      std::uint16_t* values = ids->ptr<std::uint16_t>(row);
      for (int col = 0; col < ids->cols; ++col) {
        values[col] = values[col] < table.size() ? table[values[col]] : 0;
      }
    }
  }

  // An id beyond the palette is no class of the dataset: evaluation could not score it and the
  // mapper would learn a colour no class has.
  void CheckClassIds(const cv::Mat& ids, const std::filesystem::path& path) const {
    double max_id = 0.0;
    cv::Point at;
    cv::minMaxLoc(ids, nullptr, &max_id, nullptr, &at);
    RGBDS_CHECK(max_id < palette_.size(),
                "semantic image {} holds class id {} (at x {}, y {}), expected a class id 0..{} of "
                "{}",
                path.string(), max_id, at.x, at.y, palette_.size() - 1,
                sequence_.palette_file.empty() ? std::string("the default palette")
                                               : "the palette " + sequence_.palette_file.string());
  }

  FileSequence sequence_;
};

}  // namespace

bool SettingsGiveCamera(const DatasetOpenOptions& options) {
  return options.settings != nullptr && options.settings->has_camera;
}

CameraSetup CameraFromSettings(const DatasetOpenOptions& options) {
  const Settings& settings = *options.settings;
  CameraSetup setup;
  setup.source = settings.source.empty() ? std::string("the settings")
                                         : "settings " + settings.source.string();
  setup.stored = settings.camera.camera;
  setup.stored.Check(setup.source);
  setup.output = settings.camera.EffectiveCamera();
  setup.output.Check(setup.source + " (Camera.newWidth/newHeight)");
  setup.depth_factor = settings.rgbd.depth_map_factor;
  RGBDS_CHECK(std::isfinite(setup.depth_factor) && setup.depth_factor > 0.0,
              "{}: RGBD.DepthMapFactor is {}, expected a positive stored value per metre",
              setup.source, setup.depth_factor);
  return setup;
}

CameraSetup LayoutCamera(const PinholeCamera& camera, double depth_factor,
                         const std::string& source) {
  camera.Check(source);
  return {camera, camera, depth_factor, source};
}

double FramesPerSecond(const DatasetOpenOptions& options) {
  return options.settings != nullptr ? options.settings->camera.fps : 30.0;
}

bool FilesAreRgb(const DatasetOpenOptions& options) {
  return options.settings == nullptr || options.settings->camera.rgb_order;
}

std::filesystem::path DatasetFolder(const std::filesystem::path& root) {
  std::error_code error;
  RGBDS_CHECK(!root.empty(), "no dataset folder given");
  RGBDS_CHECK(std::filesystem::exists(root, error), "dataset folder {} does not exist",
              root.string());
  RGBDS_CHECK(std::filesystem::is_directory(root, error), "dataset {} is not a folder",
              root.string());
  std::filesystem::path folder = std::filesystem::absolute(root, error).lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();
  return folder;
}

void RequireFolder(const std::filesystem::path& folder, const std::string& what) {
  std::error_code error;
  RGBDS_CHECK(std::filesystem::is_directory(folder, error), "missing folder {} (expected {})",
              folder.string(), what);
}

std::vector<std::optional<Pose>> PosesPerFrame(const std::filesystem::path& trajectory_path,
                                               std::size_t frame_count) {
  const Trajectory trajectory = ReadMatrixTrajectory(trajectory_path);
  RGBDS_CHECK(trajectory.size() >= frame_count,
              "{} has {} poses, expected at least {} (one per frame)", trajectory_path.string(),
              trajectory.size(), frame_count);
  std::vector<std::optional<Pose>> poses;
  poses.reserve(frame_count);
  for (std::size_t i = 0; i < frame_count; ++i) poses.emplace_back(trajectory[i].T_world_cam);
  return poses;
}

std::vector<double> TimestampsFromNumbers(const std::vector<std::int64_t>& numbers, double fps) {
  std::vector<double> timestamps;
  timestamps.reserve(numbers.size());
  for (const std::int64_t number : numbers) {
    timestamps.push_back(static_cast<double>(number) / fps);
  }
  return timestamps;
}

std::vector<double> TimestampsFromPositions(std::size_t count, double fps) {
  std::vector<double> timestamps(count);
  for (std::size_t i = 0; i < count; ++i) timestamps[i] = static_cast<double>(i) / fps;
  return timestamps;
}

void UsePaletteOfFolder(const std::filesystem::path& folder, FileSequence* sequence) {
  const std::filesystem::path path = folder / "semantic_palette.txt";
  std::error_code error;
  if (std::filesystem::is_regular_file(path, error)) {
    sequence->palette = SemanticPalette::Load(path);
    sequence->palette_file = path;
  } else {
    sequence->palette = SemanticPalette::Default();
    sequence->palette_file.clear();
  }
}

std::unique_ptr<Dataset> MakeFileSequenceDataset(FileSequence sequence) {
  const std::size_t count = sequence.frames.size();
  RGBDS_CHECK(count > 0, "dataset {} has no frames", sequence.root.string());
  RGBDS_CHECK(sequence.timestamps.size() == count && sequence.ground_truth.size() == count,
              "dataset {}: {} frames but {} timestamps and {} ground-truth entries",
              sequence.root.string(), count, sequence.timestamps.size(),
              sequence.ground_truth.size());
  const std::size_t with_ground_truth = static_cast<std::size_t>(
      std::count_if(sequence.ground_truth.begin(), sequence.ground_truth.end(),
                    [](const std::optional<Pose>& pose) { return pose.has_value(); }));
  // Reading frame 0's depth here reports a camera that does not match the files when the
  // dataset is opened rather than at the first Load().
  const std::filesystem::path& first_depth = sequence.frames.front().depth;
  CheckDepthSize(sequence.camera, first_depth,
                 ReadDepthImage(first_depth, sequence.camera.depth_factor).size());
  const std::string camera_source = sequence.camera.source;
  auto dataset = std::make_unique<FileSequenceDataset>(std::move(sequence));
  spdlog::info("{} dataset {}: {} frames ({} with ground truth), {}x{}, camera from {}",
               LayoutName(dataset->layout()), dataset->root().string(), dataset->size(),
               with_ground_truth, dataset->camera().width(), dataset->camera().height(),
               camera_source);
  return dataset;
}

}  // namespace rgbds::io_internal

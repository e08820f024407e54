#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"
#include "rgbds/io/semantic_palette.h"

namespace rgbds {

// One RGB-D(-S) frame as read from disk.
struct FrameData {
  std::size_t index = 0;
  double timestamp = 0.0;  // seconds
  cv::Mat rgb;             // CV_8UC3, RGB channel order, camera().width() x camera().height()
  cv::Mat depth;           // CV_32FC1, metres along the optical axis, 0 = missing
  cv::Mat semantic_ids;    // CV_16UC1 class ids (0 = void), empty when the dataset has none
  cv::Mat semantic_rgb;    // CV_8UC3 colour of each class id through palette(), empty when none
  std::optional<Pose> T_world_cam;  // ground truth, when the dataset has it for this frame
};

enum class DatasetLayout {
  kAuto,
  kReplicaNice,          // NICE-SLAM Replica: results/frame%06d.jpg, results/depth%06d.png, traj.txt
  kReplicaSemanticNerf,  // Semantic-NeRF Replica (and `rgbds_slam synth`): rgb/, depth/, semantic_class/
  kReplicaSgs,           // SGS-SLAM Replica: frames/, depths/, semantics_id/, semantics_color/
  kScanNet,              // color/, depth/, pose/, intrinsic/, optional label-filt/
  kTum,                  // rgb.txt, depth.txt, groundtruth.txt
  kSevenScenes,          // frame-XXXXXX.color.png|jpg, .depth.png, .pose.txt
};

// "auto", "replica-nice", "replica-semantic-nerf", "replica-sgs", "scannet", "tum", "7scenes".
std::string LayoutName(DatasetLayout layout);
// Inverse of LayoutName; throws rgbds::Error naming the value and the accepted names.
DatasetLayout ParseLayout(const std::string& name);

// A sequence of frames, streamed from disk: only file lists and poses are held in memory, images
// are read by Load(). Implementations are immutable after construction, so Load() may be called
// from several threads at once.
class Dataset {
 public:
  virtual ~Dataset() = default;

  virtual DatasetLayout layout() const = 0;
  const std::filesystem::path& root() const { return root_; }
  // Intrinsics of the images Load() returns (after any resize the settings ask for).
  const PinholeCamera& camera() const { return camera_; }
  std::size_t size() const { return timestamps_.size(); }
  double timestamp(std::size_t index) const { return timestamps_.at(index); }
  // Ground truth T_world_cam of a frame, without reading images.
  const std::optional<Pose>& ground_truth(std::size_t index) const {
    return ground_truth_.at(index);
  }
  bool has_semantics() const { return has_semantics_; }
  // Colours of the semantic class ids (the dataset's own palette file or the default palette).
  const SemanticPalette& palette() const { return palette_; }

  // Reads frame `index` from disk. Throws rgbds::Error naming the file for a missing, unreadable
  // or truncated image, a size mismatch, or depth that is not 16-bit single-channel.
  virtual FrameData Load(std::size_t index) const = 0;

 protected:
  std::filesystem::path root_;
  PinholeCamera camera_;
  std::vector<double> timestamps_;
  std::vector<std::optional<Pose>> ground_truth_;
  bool has_semantics_ = false;
  SemanticPalette palette_;
};

struct DatasetOpenOptions {
  // Layout to read; kAuto detects it from the folder's contents.
  DatasetLayout layout = DatasetLayout::kAuto;
  // Settings of the sequence, when a settings file was given: its camera (and resize) and depth
  // factor override what the layout would assume; Dataset.* keys configure the readers.
  const Settings* settings = nullptr;
};

// Detects the layout of `root` from the files it holds. Throws rgbds::Error listing what was
// looked for when no layout matches.
DatasetLayout DetectLayout(const std::filesystem::path& root);

// Opens a dataset folder. Throws rgbds::Error for a missing folder, an empty sequence or a
// malformed list / pose file (naming the file, the line and what was expected).
std::unique_ptr<Dataset> OpenDataset(const std::filesystem::path& root,
                                     const DatasetOpenOptions& options = {});

}  // namespace rgbds

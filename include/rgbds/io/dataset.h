#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"
#include "rgbds/io/semantic_palette.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds {

// One RGB-D(-S) frame as read from disk.
struct FrameData {
  std::size_t index = 0;   // position in the dataset, 0..size()-1
  double timestamp = 0.0;  // seconds (the layout's own, or frame number / Camera.fps)
  cv::Mat rgb;             // CV_8UC3, RGB channel order, camera().width() x camera().height()
  cv::Mat depth;           // CV_32FC1, metres along the optical axis, 0 = missing
  cv::Mat semantic_ids;    // CV_16UC1 class ids (0 = void), empty when the dataset has none
  cv::Mat semantic_rgb;    // CV_8UC3 colour of each class id through palette(), empty when none
  std::optional<Pose> T_world_cam;  // ground truth, when the dataset has it for this frame
};

enum class DatasetLayout {
  kAuto,
  kReplicaNice,  // NICE-SLAM Replica: results/frame%06d.jpg, results/depth%06d.png, traj.txt
  kReplicaSemanticNerf,  // Semantic-NeRF Replica (and `rgbds_slam synth`): rgb/, depth/,
                         // semantic_class/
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
  // The trajectory an estimate is evaluated against (rgbds_eval associates the estimate with it
  // by timestamp). TUM: every pose of groundtruth.txt (motion capture at 100 Hz), as TUM's
  // evaluate_ate.py uses it, rather than the per-frame nearest poses of ground_truth(i), which are
  // up to Dataset.maxTimeDifference away from the frame time (centimetres at fr1 speeds). Other
  // layouts: the per-frame ground truth, GroundTruthTrajectory(*this). Sorted by timestamp.
  virtual Trajectory ReferenceTrajectory() const;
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

// Opens a dataset folder. The layout is options.layout, else the settings' Dataset.layout, else
// detected. Throws rgbds::Error for a missing folder, an empty sequence, a missing frame in the
// middle of a sequence, a malformed list / pose file (naming the file, the line and what was
// expected), unsorted or duplicated TUM timestamps, a non-finite or non-rigid ground-truth pose
// (ScanNet's all -inf poses excepted: those frames get no ground truth) and a first depth image
// whose size does not match the camera.
//
// Per layout (defaults apply without a settings camera):
//   replica-nice           cam_params.json (scene folder or its parent), depth / its "scale"
//   replica-semantic-nerf  fx = fy = W/2, cx = (W-1)/2, cy = (H-1)/2, depth in mm, palette from
//                          semantic_palette.txt when present
//   replica-sgs            camera and depth factor from the settings (required)
//   scannet                intrinsic/intrinsic_depth.txt at the depth resolution, colour and
//                          labels resized to it, depth in mm
//   tum                    published fr1/fr2/fr3 intrinsics from the folder name, depth / 5000,
//                          frames without a depth within Dataset.maxTimeDifference dropped
//   7scenes                585, 585, 320, 240 at 640x480, depth in mm, 65535 = missing
// Layouts with one pose line per frame (replica-*) have timestamps k / Camera.fps for the k-th
// frame; ScanNet and 7-Scenes frame number / Camera.fps.
std::unique_ptr<Dataset> OpenDataset(const std::filesystem::path& root,
                                     const DatasetOpenOptions& options = {});

// The frames that have ground truth, as a trajectory (timestamp, T_world_cam). For evaluation use
// Dataset::ReferenceTrajectory(), which is finer for TUM.
Trajectory GroundTruthTrajectory(const Dataset& dataset);

}  // namespace rgbds

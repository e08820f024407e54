#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rgbds/io/dataset.h"

// What every layout reader builds: per-frame file paths plus how to decode them. The layouts
// differ only in how they find files, poses and the camera; reading a frame is the same for all.
namespace rgbds::io_internal {

struct FrameFiles {
  std::filesystem::path rgb;
  std::filesystem::path depth;
  std::filesystem::path semantic;  // empty when the dataset has no semantics
};

// The camera and depth scale a reader uses: the settings' when they give a camera, else the
// layout's own.
struct CameraSetup {
  PinholeCamera stored;       // intrinsics of the images as stored on disk
  PinholeCamera output;       // intrinsics of the images Load() returns (Camera.newWidth/Height)
  double depth_factor = 1.0;  // stored depth value per metre
  std::string source;         // where the camera came from, for messages
};

// Whether the settings of `options` give camera intrinsics (which then override the layout's).
bool SettingsGiveCamera(const DatasetOpenOptions& options);
// The settings' camera, resize and RGBD.DepthMapFactor; requires SettingsGiveCamera(options).
CameraSetup CameraFromSettings(const DatasetOpenOptions& options);
// A layout's own camera (no resize).
CameraSetup LayoutCamera(const PinholeCamera& camera, double depth_factor,
                         const std::string& source);
// Camera.fps of the settings (30 without settings): timestamps of layouts that have none.
double FramesPerSecond(const DatasetOpenOptions& options);
// Camera.RGB of the settings (true without settings).
bool FilesAreRgb(const DatasetOpenOptions& options);

struct FileSequence {
  DatasetLayout layout = DatasetLayout::kAuto;
  std::filesystem::path root;
  CameraSetup camera;
  bool files_are_rgb = true;
  // Stored depth value that also means "missing", besides 0 (7-Scenes: 65535); 0 = none.
  std::uint16_t invalid_depth = 0;
  // ScanNet stores colour (and labels) at a higher resolution than depth: resize them to the
  // depth image, whose intrinsics the camera describes.
  bool resize_colour_to_depth = false;
  std::vector<FrameFiles> frames;
  std::vector<double> timestamps;
  std::vector<std::optional<Pose>> ground_truth;
  // Every pose of a ground-truth file that is sampled finer than the frames (TUM's 100 Hz
  // groundtruth.txt): Dataset::ReferenceTrajectory(). Empty: the per-frame ground truth is it.
  Trajectory reference_trajectory;
  bool has_semantics = false;
  // Raw stored id -> class id (ScanNet ids -> NYU40); ids beyond the table map to 0 (void).
  // Empty: ids are used as stored.
  std::vector<std::uint16_t> label_map;
  SemanticPalette palette = SemanticPalette::Default();
  // Where the palette comes from, for messages; empty: the default palette. Load() refuses a
  // class id beyond the palette.
  std::filesystem::path palette_file;
};

// `root` as an absolute, normalised folder path without a trailing separator (so that its name
// and parent are meaningful). Throws rgbds::Error when it is missing or not a folder.
std::filesystem::path DatasetFolder(const std::filesystem::path& root);

// Throws rgbds::Error "missing folder X (expected <what>)" unless `folder` is a folder.
void RequireFolder(const std::filesystem::path& folder, const std::string& what);

// Ground truth for `frame_count` frames from a pose file with one pose per frame in order (line k
// = frame k). Extra poses are fine (a cut-down sequence); fewer poses than frames is an error.
std::vector<std::optional<Pose>> PosesPerFrame(const std::filesystem::path& trajectory_path,
                                               std::size_t frame_count);

// Frame numbers / fps (layouts with one file per frame and per pose: the number is the index in
// the recorded stream, gaps included).
std::vector<double> TimestampsFromNumbers(const std::vector<std::int64_t>& numbers, double fps);
// Position / fps (layouts whose pose file is one line per frame: line k = k-th frame, the way
// NICE-SLAM's and SGS-SLAM's loaders pair them, and the timestamps ReadMatrixTrajectory gives).
std::vector<double> TimestampsFromPositions(std::size_t count, double fps);

// Sets the palette of `sequence`: the palette file `semantic_palette.txt` of `folder` when
// present, else the default palette.
void UsePaletteOfFolder(const std::filesystem::path& folder, FileSequence* sequence);

// Checks the sequence (non-empty, consistent sizes, frame 0's depth image matching the camera)
// and wraps it as a Dataset. Throws rgbds::Error naming the folder or file.
std::unique_ptr<Dataset> MakeFileSequenceDataset(FileSequence sequence);

}  // namespace rgbds::io_internal

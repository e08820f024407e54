#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/io/trajectory_io.h"

namespace rgbds {

// One sample of the mapper's progress, as `rgbds_slam run` records it about once a second.
struct MappingTimelineSample {
  double seconds = 0.0;     // since the start of the run
  double frames = 0.0;      // sequence frames tracked so far
  double keyframes = 0.0;   // keyframes the mapper has received so far
  double gaussians = 0.0;   // Gaussians in the map
  double iterations = 0.0;  // mapping optimiser steps so far, in total
};

// Timing a run recorded in RUN/timing.json; every field is optional in the file.
//
//   {"tracking_ms": [per-frame tracking time, ms], "mapping_iterations": N,
//    "mapping_seconds": S, "keyframes_mapped": K, "frames": F, "wall_seconds": W,
//    "peak_memory_mb": M, "exposure": "off" | "global" | "channel",
//    "mapping_timeline": [{"seconds": t, "frames": F, "keyframes": K, "gaussians": G,
//                          "iterations": I}, ...]}
//
// Every mapping_timeline sample needs all five fields (finite, >= 0) and the samples are in time
// order (non-decreasing seconds).
struct RunTiming {
  std::vector<double> tracking_ms;                      // one entry per tracked frame
  std::optional<double> mapping_iterations;             // Gaussian-mapping optimiser steps in total
  std::optional<double> mapping_seconds;                // wall time the mapper spent
  std::optional<double> keyframes_mapped;               // keyframes the mapper received
  std::optional<double> frames;                         // sequence frames processed
  std::optional<double> wall_seconds;                   // the whole run
  std::optional<double> peak_memory_mb;                 // peak resident memory
  std::vector<MappingTimelineSample> mapping_timeline;  // in time order; empty when absent
  // Gaussian.exposure of the run ("off", "global", "channel"); absent in older runs.
  std::optional<std::string> exposure;
};

// The files of a run folder (ARCHITECTURE.md) that evaluation reads:
//   trajectory.txt          TUM format, every frame (required)
//   keyframes.txt           TUM format, the keyframes (optional; needed by keyframe protocols)
//   renders/rgb_N.png       8-bit RGB render of sequence frame N (optional)
//   renders/depth_N.exr     32-bit float depth in metres (what `rgbds_slam render` writes), or
//   renders/depth_N.tiff    32-bit float depth in metres, or
//   renders/depth_N.png     uint16 depth in the dataset's depth factor (RGBD.DepthMapFactor)
//   renders/semantic_N.png  8-bit RGB semantic colours (decoded by nearest palette colour)
//   timing.json             see RunTiming (optional)
class RunFolder {
 public:
  // Throws rgbds::Error naming the file for a missing folder or trajectory.txt, a malformed
  // trajectory or keyframe file, or a timing.json that is not valid JSON of the documented shape.
  static RunFolder Read(const std::filesystem::path& root);

  const std::filesystem::path& root() const { return root_; }
  const Trajectory& trajectory() const { return trajectory_; }
  const std::optional<Trajectory>& keyframes() const { return keyframes_; }
  const std::optional<RunTiming>& timing() const { return timing_; }
  bool has_renders() const { return std::filesystem::is_directory(root_ / "renders"); }

  // Renders of sequence frame `index`; empty cv::Mat when the file does not exist. Throws
  // rgbds::Error for a file that exists but cannot be decoded or has the wrong type.
  cv::Mat LoadRgbRender(std::size_t index) const;  // CV_8UC3 RGB
  // CV_32FC1 metres; the first of depth_N.exr, .tiff, .png that exists (a PNG is divided by
  // `png_depth_factor`, the stored value per metre).
  cv::Mat LoadDepthRender(std::size_t index, double png_depth_factor) const;
  cv::Mat LoadSemanticRender(std::size_t index) const;  // CV_8UC3 RGB

 private:
  std::filesystem::path root_;
  Trajectory trajectory_;
  std::optional<Trajectory> keyframes_;
  std::optional<RunTiming> timing_;
};

}  // namespace rgbds

#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds::synth {

// The first comment line of every settings.yaml this module writes: it marks a folder as an
// earlier output that may be replaced.
extern const char kSettingsMarker[];

// Makes `out_dir` ready for a new sequence: creates it (and rgb/, depth/, semantic_class/) or,
// when it exists, checks that it is empty or an earlier synthetic output and deletes that output's
// files. Throws rgbds::Error naming the folder (or the foreign entry) otherwise.
void PrepareOutputFolder(const std::filesystem::path& out_dir);

// The ORB-SLAM3-style settings of the sequence (see config/synthetic.yaml).
std::string SettingsYamlText(const SyntheticOptions& options, const PinholeCamera& camera);

// One row-major 4x4 T_world_cam per line, shortest round-trip decimal form (full precision).
std::string MatrixTrajectoryText(const std::vector<Pose>& poses);

void WriteTextFile(const std::filesystem::path& path, const std::string& text);

// Writes rgb/rgb_N.png (8-bit RGB), depth/depth_N.png (uint16 millimetres, 0 = missing) and
// semantic_class/semantic_class_N.png (uint8 class ids). `rgb` is CV_8UC3 in RGB order and
// `depth` CV_32FC1 in metres.
void WriteFrameImages(const std::filesystem::path& out_dir, int index, const cv::Mat& rgb,
                      const cv::Mat& depth, const cv::Mat& class_ids);

}  // namespace rgbds::synth

#pragma once

// Helpers for the io tests: temporary dataset folders written with known pixels and poses.

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "rgbds/core/error.h"
#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"

namespace rgbds::test {

// A fresh folder for the running test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = fmt::format("rgbds_io_{}_{}_{}", info->test_suite_name(), info->name(),
                                   static_cast<long>(::getpid()));
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code error;
    std::filesystem::remove_all(path_, error);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& relative) const { return path_ / relative; }

 private:
  std::filesystem::path path_;
};

inline void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream stream(path);
  stream << text;
  ASSERT_TRUE(stream.good()) << path;
}

// The RGB value the tests write at (x, y) of frame `frame`: distinct per channel so that a
// swapped channel order shows.
inline cv::Vec3b TestColour(int x, int y, int frame) {
  return cv::Vec3b(static_cast<std::uint8_t>(200 + frame), static_cast<std::uint8_t>(4 * x),
                   static_cast<std::uint8_t>(3 * y));
}

// Writes the test pattern (stored R, G, B as TestColour) with OpenCV, which expects BGR.
inline void WriteRgbPattern(const std::filesystem::path& path, int width, int height, int frame) {
  std::filesystem::create_directories(path.parent_path());
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const cv::Vec3b rgb = TestColour(x, y, frame);
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(rgb[2], rgb[1], rgb[0]);
    }
  }
  ASSERT_TRUE(cv::imwrite(path.string(), bgr)) << path;
}

// The stored 16-bit depth value the tests write at (x, y) of frame `frame`; (0, 0) is 0 (missing).
inline std::uint16_t TestDepthValue(int x, int y, int frame) {
  return x == 0 && y == 0 ? 0 : static_cast<std::uint16_t>(1000 + 100 * frame + 10 * x + y);
}

inline void WriteDepthPattern(const std::filesystem::path& path, int width, int height, int frame) {
  std::filesystem::create_directories(path.parent_path());
  cv::Mat depth(height, width, CV_16UC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) depth.at<std::uint16_t>(y, x) = TestDepthValue(x, y, frame);
  }
  ASSERT_TRUE(cv::imwrite(path.string(), depth)) << path;
}

// Class id at (x, y): bands of 4 columns, ids 0..7.
inline std::uint16_t TestLabel(int x, int y, int frame) {
  return static_cast<std::uint16_t>((x / 4 + frame) % 8);
}

inline void WriteLabelPattern(const std::filesystem::path& path, int width, int height, int frame,
                              int cv_type = CV_8UC1) {
  std::filesystem::create_directories(path.parent_path());
  cv::Mat labels(height, width, CV_16UC1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) labels.at<std::uint16_t>(y, x) = TestLabel(x, y, frame);
  }
  if (cv_type != CV_16UC1) labels.convertTo(labels, cv_type);
  ASSERT_TRUE(cv::imwrite(path.string(), labels)) << path;
}

// Ground truth of frame `frame`: a rotation about a tilted axis and a translation.
inline Pose TestPose(int frame) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, 1.0, -0.3).normalized();
  return MakePose(Eigen::AngleAxisd(0.1 * frame + 0.05, axis).toRotationMatrix(),
                  Eigen::Vector3d(0.5 * frame, -0.25, 1.0 + 0.125 * frame));
}

// A row-major 4x4 matrix on one line with full precision.
inline std::string MatrixLine(const Pose& pose) {
  std::string line;
  const Eigen::Matrix4d matrix = pose.matrix();
  for (int i = 0; i < 16; ++i) line += fmt::format("{}{:.17g}", i ? " " : "", matrix(i / 4, i % 4));
  return line + "\n";
}

// The same as 4 lines of 4 (ScanNet, 7-Scenes).
inline std::string MatrixBlock(const Pose& pose) {
  std::string text;
  const Eigen::Matrix4d matrix = pose.matrix();
  for (int row = 0; row < 4; ++row) {
    text += fmt::format("{:.17g} {:.17g} {:.17g} {:.17g}\n", matrix(row, 0), matrix(row, 1),
                        matrix(row, 2), matrix(row, 3));
  }
  return text;
}

// Replaces a file by its first `keep_fraction` bytes.
inline void TruncateFile(const std::filesystem::path& path, double keep_fraction = 0.5) {
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, static_cast<std::uintmax_t>(size * keep_fraction));
}

// Settings as a settings file with a camera would give them.
inline Settings SettingsWithCamera(const PinholeCamera& camera, double depth_factor) {
  Settings settings;
  settings.has_camera = true;
  settings.camera.camera = camera;
  settings.rgbd.depth_map_factor = depth_factor;
  return settings;
}

// A plain loop: GCC 12 warns falsely about Eigen's AVX-512 reduction of 4x4 matrices.
inline double MaxAbsDifference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  double largest = 0.0;
  for (int i = 0; i < 16; ++i)
    largest = std::max(largest, std::abs(a(i / 4, i % 4) - b(i / 4, i % 4)));
  return largest;
}

inline void ExpectPoseNear(const Pose& actual, const Pose& expected, double tolerance = 1e-9) {
  EXPECT_LT(MaxAbsDifference(actual.matrix(), expected.matrix()), tolerance)
      << "actual\n"
      << actual.matrix() << "\nexpected\n"
      << expected.matrix();
}

}  // namespace rgbds::test

// Expects `statement` to throw rgbds::Error whose message contains `substring`.
#define EXPECT_RGBDS_ERROR(statement, substring)                                      \
  do {                                                                                \
    try {                                                                             \
      statement;                                                                      \
      ADD_FAILURE() << "expected rgbds::Error containing '" << (substring) << "'";    \
    } catch (const ::rgbds::Error& error) {                                           \
      EXPECT_NE(std::string(error.what()).find(substring), std::string::npos)         \
          << "message: " << error.what() << "\nexpected to contain: " << (substring); \
    }                                                                                 \
  } while (false)

#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace rgbds {

// Image files of the dataset layouts. Every reader throws rgbds::Error naming the file for a
// missing or unreadable file, an image that does not decode (truncated or not an image) and an
// image of the wrong type, so that a broken dataset is reported by file rather than by a crash.

// Decodes an image as stored (cv::IMREAD_UNCHANGED: bit depth and channels kept, no EXIF
// rotation). `role` names the image in messages ("rgb image", "depth image").
cv::Mat ReadImageUnchanged(const std::filesystem::path& path, const std::string& role);

// An 8-bit colour (or grey) image as CV_8UC3 in RGB channel order. `stored_rgb` is ORB-SLAM3's
// Camera.RGB: false means the file's red and blue channels are swapped (the data is BGR).
cv::Mat ReadRgbImage(const std::filesystem::path& path, bool stored_rgb = true);

// A 16-bit single-channel depth image as CV_32FC1 metres: value / depth_factor, where
// depth_factor is the stored value per metre (RGBD.DepthMapFactor). 0 stays 0 (missing), and so
// does `invalid_value` when non-zero (7-Scenes marks invalid pixels 65535).
cv::Mat ReadDepthImage(const std::filesystem::path& path, double depth_factor,
                       std::uint16_t invalid_value = 0);

// An 8- or 16-bit single-channel image of class ids as CV_16UC1.
cv::Mat ReadLabelImage(const std::filesystem::path& path);

// Writes a CV_8UC3 RGB image (PNG, JPEG, ... by extension).
void WriteRgbImage(const std::filesystem::path& path, const cv::Mat& rgb);
// Writes CV_32FC1 metres as a 16-bit PNG of round(metres * depth_factor); non-finite, negative
// and out-of-range values are written as 0 (missing).
void WriteDepthImage(const std::filesystem::path& path, const cv::Mat& depth_metres,
                     double depth_factor);
// Writes CV_8UC1 or CV_16UC1 class ids as a PNG of the same depth.
void WriteLabelImage(const std::filesystem::path& path, const cv::Mat& class_ids);

// "8-bit 3-channel", "16-bit single-channel", "32-bit float single-channel": for messages.
std::string DescribeImageType(const cv::Mat& image);

}  // namespace rgbds

#pragma once

#include <filesystem>

#include <opencv2/core.hpp>

namespace rgbds {

// Float images as OpenEXR through OpenImageIO: metric depth without the quantisation and range of
// a 16-bit PNG (e.g. rendered depth, depth_N.exr).

// Writes a CV_32FC1 image (one channel named "Y", which viewers show as grey) or a CV_32FC3 image
// (channels R G B, in the Mat's channel order) as float32 EXR with lossless ZIP compression.
// Throws rgbds::Error naming the file for another image type, an empty image or a failed write.
void WriteFloatExr(const std::filesystem::path& path, const cv::Mat& image);

// Reads the first 1 or 3 channels of an EXR (or any format OpenImageIO reads) as CV_32FC1 or
// CV_32FC3, converted to float. Throws rgbds::Error naming the file for a missing or undecodable
// file and for a channel count other than 1 or 3 (a 4-channel RGBA file reads as RGB).
cv::Mat ReadFloatExr(const std::filesystem::path& path);

}  // namespace rgbds

#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/eval/run_folder.h"

namespace rgbds {

// Sequence indices below `frame_count` that have a render (rgb_N, depth_N or semantic_N) in
// RUN/renders/, sorted; empty when there is no renders folder.
std::vector<std::size_t> RenderedFrames(const RunFolder& run, std::size_t frame_count);

// At most `count` of `frames`, evenly spaced from the first to the last.
std::vector<std::size_t> EvenlySpaced(const std::vector<std::size_t>& frames, std::size_t count);

// How to resample an image to a smaller width.
enum class Resampling {
  kArea,     // averaging: photographs
  kNearest,  // no new values: class colours, depth with holes
};

// `image` scaled down to at most `max_width` pixels wide (aspect kept); unchanged when narrower.
cv::Mat Downscaled(const cv::Mat& image, int max_width, Resampling resampling);

// The depth range of the valid (finite, > 0) pixels of both CV_32FC1 images, either of which may
// be empty; {0, 0} when neither has one.
struct DepthRange {
  double low = 0.0;
  double high = 0.0;
};
DepthRange ValidDepthRange(const cv::Mat& depth_a, const cv::Mat& depth_b);

// CV_32FC1 metres -> CV_8UC3 RGB through the turbo colour map over `range`; pixels without depth
// are black.
cv::Mat ColourMappedDepth(const cv::Mat& depth, const DepthRange& range);

// The turbo colour map at `stops` evenly spaced points from low to high, as CSS "#rrggbb".
std::vector<std::string> DepthScaleColours(int stops);

// An <img> element showing a CV_8UC3 RGB image as an inline PNG (base64 data URI); `alt` is
// escaped. Throws rgbds::Error when PNG encoding fails.
std::string InlinePngImage(const cv::Mat& rgb, const std::string& alt);

}  // namespace rgbds

#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"

namespace rgbds::features {

// Hamming distance of two 256-bit descriptors (32 bytes each).
inline int HammingDistance(const std::uint8_t* a, const std::uint8_t* b) {
  // A 64-bit accumulator: with an int one, GCC 12 at -march=native (AVX-512 VPOPCNTDQ) folds the
  // vectorised loop wrongly on constant inputs (all-ones against all-zeros gave -4).
  std::uint64_t distance = 0;
  for (int word = 0; word < 4; ++word) {
    std::uint64_t wa = 0;
    std::uint64_t wb = 0;
    std::memcpy(&wa, a + 8 * word, 8);
    std::memcpy(&wb, b + 8 * word, 8);
    distance += static_cast<std::uint64_t>(__builtin_popcountll(wa ^ wb));
  }
  return static_cast<int>(distance);
}

// Distance between row `ra` of `a` and row `rb` of `b` (CV_8U, 32 columns).
inline int HammingDistance(const cv::Mat& a, int ra, const cv::Mat& b, int rb) {
  return HammingDistance(a.ptr<std::uint8_t>(ra), b.ptr<std::uint8_t>(rb));
}

// Undistorted positions of keypoints (the distortion model of `camera`; a copy when it has none).
std::vector<Eigen::Vector2f> UndistortKeypoints(const PinholeCamera& camera,
                                                const std::vector<cv::KeyPoint>& keypoints);

// The axis-aligned box that holds the undistorted image (its corners and edge midpoints
// undistorted), which can be larger or smaller than the raw image.
struct ImageBounds {
  float min_x = 0.0f;
  float min_y = 0.0f;
  float max_x = 0.0f;
  float max_y = 0.0f;
  bool Contains(float x, float y) const {
    return x >= min_x && x < max_x && y >= min_y && y < max_y;
  }
};
ImageBounds UndistortedBounds(const PinholeCamera& camera);

// Buckets undistorted keypoints into a grid of cells (64 x 48 by default) over `bounds`, for
// window searches around a predicted position. Points outside `bounds` go to the nearest border
// cell, so that no point is ever lost to a search. Throws rgbds::Error when `levels` is not the
// size of `points`, the grid has no cells or `bounds` is empty.
class FeatureGrid {
 public:
  FeatureGrid() = default;
  FeatureGrid(const std::vector<Eigen::Vector2f>& points, const std::vector<int>& levels,
              const ImageBounds& bounds, int columns = 64, int rows = 48);

  // Indices (ascending) of the points within the square window of half-size `radius` around
  // (x, y) (|px - x| <= radius and |py - y| <= radius) whose level is in [min_level, max_level];
  // a negative bound is open.
  std::vector<std::size_t> InArea(float x, float y, float radius, int min_level = -1,
                                  int max_level = -1) const;
  // The same into `indices` (cleared first), so that a caller searching many windows reuses one
  // buffer instead of allocating per window.
  void InArea(float x, float y, float radius, int min_level, int max_level,
              std::vector<std::size_t>* indices) const;

  std::size_t size() const { return points_.size(); }

 private:
  std::vector<Eigen::Vector2f> points_;
  std::vector<int> levels_;
  ImageBounds bounds_;
  int columns_ = 0;
  int rows_ = 0;
  float cell_width_inverse_ = 0.0f;
  float cell_height_inverse_ = 0.0f;
  std::vector<std::uint32_t> cell_start_;   // columns_ * rows_ + 1 offsets into cell_points_
  std::vector<std::uint32_t> cell_points_;  // point indices, by cell
};

// The best and second-best candidate of a descriptor search, for the ratio test.
struct BestTwoMatches {
  int best_distance = 256;
  int second_distance = 256;
  int best_index = -1;
  int best_level = -1;
  int second_level = -1;

  void Add(int distance, int index, int level);
  // True when a best candidate exists within `max_distance` and, if a second one exists on the
  // same pyramid level, best < ratio * second (ORB-SLAM's rule; a second match on another level
  // does not make the match ambiguous). Searches that ignore levels pass the same level to Add.
  bool Accept(int max_distance, float ratio) const;
};

// Orientation consistency of a set of matches: the difference of keypoint angles is binned into
// 30 bins of 12 degrees (bin k centred on 12 k degrees); matches outside the 3 most populated bins
// (bins with fewer than 10 % of the top bin's count excluded) are reported as inconsistent.
class RotationHistogram {
 public:
  static constexpr int kBins = 30;

  // `angle_a` and `angle_b` in degrees (cv::KeyPoint::angle); `match` is the caller's id.
  void Add(float angle_a, float angle_b, int match);
  // The ids (ascending) of the matches not in the dominant bins; none for an empty histogram.
  std::vector<int> Inconsistent() const;

 private:
  std::array<std::vector<int>, kBins> bins_;
};

// ORB-SLAM's thresholds for 256-bit descriptors.
constexpr int kHammingThresholdHigh = 100;
constexpr int kHammingThresholdLow = 50;

}  // namespace rgbds::features

#include "rgbds/features/feature_matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "rgbds/core/error.h"

namespace rgbds::features {

std::vector<Eigen::Vector2f> UndistortKeypoints(const PinholeCamera& camera,
                                                const std::vector<cv::KeyPoint>& keypoints) {
  std::vector<Eigen::Vector2f> undistorted;
  undistorted.reserve(keypoints.size());
  if (camera.distortion().IsZero()) {
    for (const cv::KeyPoint& keypoint : keypoints) {
      undistorted.emplace_back(keypoint.pt.x, keypoint.pt.y);
    }
    return undistorted;
  }
  for (const cv::KeyPoint& keypoint : keypoints) {
    const Eigen::Vector2d pixel = camera.Undistort(Eigen::Vector2d(keypoint.pt.x, keypoint.pt.y));
    undistorted.push_back(pixel.cast<float>());
  }
  return undistorted;
}

ImageBounds UndistortedBounds(const PinholeCamera& camera) {
  const auto width = static_cast<double>(camera.width());
  const auto height = static_cast<double>(camera.height());
  if (camera.distortion().IsZero()) {
    return {0.0f, 0.0f, static_cast<float>(width), static_cast<float>(height)};
  }
  // Barrel distortion pushes the undistorted corners outwards and pincushion the edge midpoints,
  // so both sets bound the undistorted image.
  const Eigen::Vector2d outline[8] = {
      {0.0, 0.0},         {width, 0.0},          {0.0, height},       {width, height},
      {0.5 * width, 0.0}, {0.5 * width, height}, {0.0, 0.5 * height}, {width, 0.5 * height}};
  Eigen::Vector2d minimum = camera.Undistort(outline[0]);
  Eigen::Vector2d maximum = minimum;
  for (const Eigen::Vector2d& pixel : outline) {
    const Eigen::Vector2d undistorted = camera.Undistort(pixel);
    minimum = minimum.cwiseMin(undistorted);
    maximum = maximum.cwiseMax(undistorted);
  }
  return {static_cast<float>(minimum.x()), static_cast<float>(minimum.y()),
          static_cast<float>(maximum.x()), static_cast<float>(maximum.y())};
}

FeatureGrid::FeatureGrid(const std::vector<Eigen::Vector2f>& points, const std::vector<int>& levels,
                         const ImageBounds& bounds, int columns, int rows)
    : points_(points), levels_(levels), bounds_(bounds), columns_(columns), rows_(rows) {
  RGBDS_CHECK(levels.size() == points.size(),
              "FeatureGrid: {} points but {} levels, expected one level per point", points.size(),
              levels.size());
  RGBDS_CHECK(columns > 0 && rows > 0, "FeatureGrid: grid of {}x{} cells, expected positive sizes",
              columns, rows);
  RGBDS_CHECK(bounds.max_x > bounds.min_x && bounds.max_y > bounds.min_y,
              "FeatureGrid: bounds [{}, {}) x [{}, {}) are empty", bounds.min_x, bounds.max_x,
              bounds.min_y, bounds.max_y);
  cell_width_inverse_ = static_cast<float>(columns) / (bounds.max_x - bounds.min_x);
  cell_height_inverse_ = static_cast<float>(rows) / (bounds.max_y - bounds.min_y);
  // Compressed rows: the points of cell c are cell_points_[cell_start_[c] .. cell_start_[c + 1]),
  // in ascending order. Two flat arrays instead of a vector per cell: a keyframe keeps its grid
  // for the whole run, and 64 x 48 empty vectors alone took 74 KB of it.
  RGBDS_CHECK(points_.size() < std::numeric_limits<std::uint32_t>::max(),
              "FeatureGrid: {} points, expected fewer than 2^32", points_.size());
  const std::size_t cell_count = static_cast<std::size_t>(columns) * static_cast<std::size_t>(rows);
  std::vector<std::uint32_t> cell_of(points_.size());
  cell_start_.assign(cell_count + 1, 0);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    const int column = std::clamp(
        static_cast<int>(std::floor((points_[i].x() - bounds_.min_x) * cell_width_inverse_)), 0,
        columns_ - 1);
    const int row = std::clamp(
        static_cast<int>(std::floor((points_[i].y() - bounds_.min_y) * cell_height_inverse_)), 0,
        rows_ - 1);
    cell_of[i] = static_cast<std::uint32_t>(row * columns_ + column);
    ++cell_start_[cell_of[i] + 1];
  }
  for (std::size_t cell = 0; cell < cell_count; ++cell) cell_start_[cell + 1] += cell_start_[cell];
  cell_points_.resize(points_.size());
  std::vector<std::uint32_t> next(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    cell_points_[next[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
}

std::vector<std::size_t> FeatureGrid::InArea(float x, float y, float radius, int min_level,
                                             int max_level) const {
  std::vector<std::size_t> indices;
  InArea(x, y, radius, min_level, max_level, &indices);
  return indices;
}

void FeatureGrid::InArea(float x, float y, float radius, int min_level, int max_level,
                         std::vector<std::size_t>* found) const {
  std::vector<std::size_t>& indices = *found;
  indices.clear();
  if (points_.empty() || !(radius >= 0.0f)) {
    return;
  }
  // Points outside the bounds sit in the border cells, so clamping the window's cells to the grid
  // still visits every point that can be inside the window.
  auto cell_column = [&](float value) {
    const float cell = std::floor((value - bounds_.min_x) * cell_width_inverse_);
    return static_cast<int>(std::clamp(cell, 0.0f, static_cast<float>(columns_ - 1)));
  };
  auto cell_row = [&](float value) {
    const float cell = std::floor((value - bounds_.min_y) * cell_height_inverse_);
    return static_cast<int>(std::clamp(cell, 0.0f, static_cast<float>(rows_ - 1)));
  };
  const int first_column = cell_column(x - radius);
  const int last_column = cell_column(x + radius);
  const int first_row = cell_row(y - radius);
  const int last_row = cell_row(y + radius);
  for (int row = first_row; row <= last_row; ++row) {
    for (int column = first_column; column <= last_column; ++column) {
      const auto cell = static_cast<std::size_t>(row * columns_ + column);
      for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
        const std::size_t index = cell_points_[k];
        const int level = levels_[index];
        if ((min_level >= 0 && level < min_level) || (max_level >= 0 && level > max_level)) {
          continue;
        }
        if (std::abs(points_[index].x() - x) <= radius &&
            std::abs(points_[index].y() - y) <= radius) {
          indices.push_back(index);
        }
      }
    }
  }
  std::sort(indices.begin(), indices.end());
}

void BestTwoMatches::Add(int distance, int index, int level) {
  if (distance < best_distance) {
    second_distance = best_distance;
    second_level = best_level;
    best_distance = distance;
    best_index = index;
    best_level = level;
  } else if (distance < second_distance) {
    second_distance = distance;
    second_level = level;
  }
}

bool BestTwoMatches::Accept(int max_distance, float ratio) const {
  if (best_index < 0 || best_distance > max_distance) {
    return false;
  }
  // No second candidate leaves second_distance at its initial 256 (more than any distance).
  const bool has_second = second_distance < 256;
  if (has_second && second_level == best_level) {
    return static_cast<float>(best_distance) < ratio * static_cast<float>(second_distance);
  }
  return true;
}

void RotationHistogram::Add(float angle_a, float angle_b, int match) {
  float difference = std::fmod(angle_a - angle_b, 360.0f);
  if (difference < 0.0f) {
    difference += 360.0f;
  }
  // Bins centred on multiples of 12 degrees, so that "no rotation" sits mid-bin, not on an edge.
  int bin = static_cast<int>(std::lround(difference * (kBins / 360.0f)));
  if (bin >= kBins) {
    bin -= kBins;
  }
  bins_[static_cast<std::size_t>(bin)].push_back(match);
}

std::vector<int> RotationHistogram::Inconsistent() const {
  // The three most populated bins (ties to the lower bin), -1 where there is none.
  int top[3] = {-1, -1, -1};
  auto count = [&](int bin) {
    return bin < 0 ? 0 : static_cast<int>(bins_[static_cast<std::size_t>(bin)].size());
  };
  for (int bin = 0; bin < kBins; ++bin) {
    const int n = count(bin);
    if (n == 0) {
      continue;
    }
    if (n > count(top[0])) {
      top[2] = top[1];
      top[1] = top[0];
      top[0] = bin;
    } else if (n > count(top[1])) {
      top[2] = top[1];
      top[1] = bin;
    } else if (n > count(top[2])) {
      top[2] = bin;
    }
  }
  // Secondary bins are kept only when they hold a sizeable share of the top one.
  const float minimum_share = 0.1f * static_cast<float>(count(top[0]));
  if (static_cast<float>(count(top[1])) < minimum_share) {
    top[1] = -1;
    top[2] = -1;
  } else if (static_cast<float>(count(top[2])) < minimum_share) {
    top[2] = -1;
  }
  std::vector<int> inconsistent;
  for (int bin = 0; bin < kBins; ++bin) {
    if (bin == top[0] || bin == top[1] || bin == top[2]) {
      continue;
    }
    const auto& matches = bins_[static_cast<std::size_t>(bin)];
    inconsistent.insert(inconsistent.end(), matches.begin(), matches.end());
  }
  std::sort(inconsistent.begin(), inconsistent.end());
  return inconsistent;
}

}  // namespace rgbds::features

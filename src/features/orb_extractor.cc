#include "rgbds/features/orb_extractor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "brief_pattern.h"
#include "quad_tree_distribution.h"
#include "rgbds/core/error.h"

namespace rgbds::features {
namespace {

constexpr int kHalfPatchSize = 15;
// Keypoints are kept this far from a level's edges: the orientation disc (radius 15) and every
// rotated BRIEF test (radius 15) then lie inside the level image, so no patch needs padding.
constexpr int kEdgeThreshold = 19;
// FAST needs 3 pixels around a candidate, so it runs on the level less (kEdgeThreshold - 3).
constexpr int kFastBorder = kEdgeThreshold - 3;
// Side of the cells in which the lower FAST threshold replaces the initial one when the initial
// one finds nothing (ORB-SLAM's 35 px at every level).
constexpr int kCellSize = 35;
constexpr double kDegreesPerRadian = 57.29577951308232;

// umax[v] = the half-width of the orientation disc on the row at vertical offset v. The disc is
// {u^2 + v^2 <= r^2}, symmetric in u and v, so that a 90-degree rotation maps it onto itself.
const std::array<int, kHalfPatchSize + 1>& DiscHalfWidths() {
  static const std::array<int, kHalfPatchSize + 1> half_widths = [] {
    std::array<int, kHalfPatchSize + 1> widths{};
    for (int v = 0; v <= kHalfPatchSize; ++v) {
      int u = 0;
      while ((u + 1) * (u + 1) + v * v <= kHalfPatchSize * kHalfPatchSize) {
        ++u;
      }
      widths[v] = u;
    }
    return widths;
  }();
  return half_widths;
}

// Orientation (degrees, [0, 360)) of the vector from the keypoint to the intensity centroid of
// its disc (Rosin's moments m10 and m01), in the image's x-right y-down frame.
float IntensityCentroidAngle(const cv::Mat& image, const cv::Point2f& point) {
  const auto& half_widths = DiscHalfWidths();
  const auto* centre =
      image.ptr<std::uint8_t>(cvRound(point.y)) + static_cast<std::ptrdiff_t>(cvRound(point.x));
  const auto step = static_cast<std::ptrdiff_t>(image.step1());
  int m10 = 0;
  int m01 = 0;
  for (int u = -kHalfPatchSize; u <= kHalfPatchSize; ++u) {
    m10 += u * centre[u];
  }
  // Rows v and -v together: they share the half-width, and their difference is all m01 needs.
  for (int v = 1; v <= kHalfPatchSize; ++v) {
    const std::uint8_t* below = centre + v * step;
    const std::uint8_t* above = centre - v * step;
    int row_difference = 0;
    for (int u = -half_widths[v]; u <= half_widths[v]; ++u) {
      const int value_below = below[u];
      const int value_above = above[u];
      row_difference += value_below - value_above;
      m10 += u * (value_below + value_above);
    }
    m01 += v * row_difference;
  }
  float angle = static_cast<float>(std::atan2(static_cast<double>(m01), static_cast<double>(m10)) *
                                   kDegreesPerRadian);
  if (angle < 0.0f) {
    angle += 360.0f;
  }
  // atan2 of a tiny negative angle plus 360 can round up to exactly 360.
  return angle >= 360.0f ? 0.0f : angle;
}

// The pattern's 512 points as float coordinates, tests' first points at even indices and second
// points at odd ones: the layout the rotation loop below vectorises over.
struct PatternCoordinates {
  std::array<float, 2 * kBriefTests> x;
  std::array<float, 2 * kBriefTests> y;
};

const PatternCoordinates& PatternAsFloats() {
  static const PatternCoordinates coordinates = [] {
    PatternCoordinates result{};
    const auto& pattern = BriefPattern();
    for (int test = 0; test < kBriefTests; ++test) {
      result.x[2 * test] = pattern[test].first_x;
      result.y[2 * test] = pattern[test].first_y;
      result.x[2 * test + 1] = pattern[test].second_x;
      result.y[2 * test + 1] = pattern[test].second_y;
    }
    return result;
  }();
  return coordinates;
}

// The 256 rotated binary tests of one keypoint on the blurred level, 32 bytes, bit i of byte j is
// test 8 j + i. `offsets` is scratch space for the 512 rotated sample offsets.
void DescribeKeypoint(const cv::Mat& blurred, const cv::KeyPoint& keypoint,
                      std::array<int, 2 * kBriefTests>* offsets, std::uint8_t* bytes) {
  const PatternCoordinates& pattern = PatternAsFloats();
  const double angle = keypoint.angle / kDegreesPerRadian;
  const auto cosine = static_cast<float>(std::cos(angle));
  const auto sine = static_cast<float>(std::sin(angle));
  const auto step = static_cast<float>(blurred.step1());
  // A pattern point (x, y) of the keypoint's frame (x along its orientation) lies at
  // R(angle) (x, y) in the image. floor(v + 0.5) rather than cvRound so that the loop vectorises;
  // the two differ only on exact halves.
  int* offset = offsets->data();
  for (int i = 0; i < 2 * kBriefTests; ++i) {
    const float image_x = std::floor(pattern.x[i] * cosine - pattern.y[i] * sine + 0.5f);
    const float image_y = std::floor(pattern.x[i] * sine + pattern.y[i] * cosine + 0.5f);
    offset[i] = static_cast<int>(image_y * step + image_x);
  }
  const auto* centre = blurred.ptr<std::uint8_t>(cvRound(keypoint.pt.y)) +
                       static_cast<std::ptrdiff_t>(cvRound(keypoint.pt.x));
  for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
    const int* byte_offsets = offset + 16 * byte;
    unsigned value = 0;
    for (int bit = 0; bit < 8; ++bit) {
      value |=
          static_cast<unsigned>(centre[byte_offsets[2 * bit]] < centre[byte_offsets[2 * bit + 1]])
          << bit;
    }
    bytes[byte] = static_cast<std::uint8_t>(value);
  }
}

}  // namespace

OrbExtractorOptions OrbExtractorOptions::FromSettings(const OrbOptions& orb) {
  OrbExtractorOptions options;
  options.n_features = orb.n_features;
  options.scale_factor = orb.scale_factor;
  options.n_levels = orb.n_levels;
  options.ini_th_fast = orb.ini_th_fast;
  options.min_th_fast = orb.min_th_fast;
  options.Check();
  return options;
}

void OrbExtractorOptions::Check() const {
  RGBDS_CHECK(n_features > 0, "OrbExtractorOptions: n_features is {}, expected a positive count",
              n_features);
  RGBDS_CHECK(std::isfinite(scale_factor) && scale_factor > 1.0 && scale_factor < 4.0,
              "OrbExtractorOptions: scale_factor is {}, expected a value in (1, 4)", scale_factor);
  RGBDS_CHECK(n_levels >= 1 && n_levels <= 32,
              "OrbExtractorOptions: n_levels is {}, expected 1 to 32", n_levels);
  RGBDS_CHECK(ini_th_fast >= 1 && ini_th_fast <= 255,
              "OrbExtractorOptions: ini_th_fast is {}, expected 1 to 255", ini_th_fast);
  RGBDS_CHECK(min_th_fast >= 1 && min_th_fast <= ini_th_fast,
              "OrbExtractorOptions: min_th_fast is {}, expected 1 to ini_th_fast ({})", min_th_fast,
              ini_th_fast);
}

OrbExtractor::OrbExtractor(const OrbExtractorOptions& options) : options_(options) {
  options_.Check();
  const int levels = options_.n_levels;
  scale_factors_.resize(levels);
  inverse_scale_factors_.resize(levels);
  level_sigma2_.resize(levels);
  inverse_level_sigma2_.resize(levels);
  double scale = 1.0;
  for (int level = 0; level < levels; ++level) {
    scale_factors_[level] = static_cast<float>(scale);
    inverse_scale_factors_[level] = static_cast<float>(1.0 / scale);
    level_sigma2_[level] = static_cast<float>(scale * scale);
    inverse_level_sigma2_[level] = static_cast<float>(1.0 / (scale * scale));
    scale *= options_.scale_factor;
  }

  // ORB-SLAM's budgets: a geometric series of ratio 1 / scale_factor summing to n_features, the
  // last level taking what rounding leaves.
  features_per_level_.resize(levels);
  const double ratio = 1.0 / options_.scale_factor;
  double desired = options_.n_features * (1.0 - ratio) / (1.0 - std::pow(ratio, levels));
  int assigned = 0;
  for (int level = 0; level + 1 < levels; ++level) {
    features_per_level_[level] = static_cast<int>(std::lround(desired));
    assigned += features_per_level_[level];
    desired *= ratio;
  }
  features_per_level_[levels - 1] = std::max(options_.n_features - assigned, 0);

  pyramid_.resize(levels);
  blurred_levels_.resize(levels);
  level_keypoints_.resize(levels);
}

void OrbExtractor::BuildPyramid(const cv::Mat& gray) {
  gray.copyTo(pyramid_[0]);
  for (int level = 1; level < options_.n_levels; ++level) {
    const cv::Size size(
        std::max(1, cvRound(gray.cols * static_cast<double>(inverse_scale_factors_[level]))),
        std::max(1, cvRound(gray.rows * static_cast<double>(inverse_scale_factors_[level]))));
    // From the level above rather than from the input: each step shrinks by scale_factor only,
    // so bilinear sampling does not alias.
    cv::resize(pyramid_[level - 1], pyramid_[level], size, 0.0, 0.0, cv::INTER_LINEAR);
  }
}

void OrbExtractor::DetectLevel(int level, std::vector<cv::KeyPoint>* keypoints) {
  keypoints->clear();
  const cv::Mat& image = pyramid_[level];
  const int budget = features_per_level_[level];
  const int region_width = image.cols - 2 * kFastBorder;
  const int region_height = image.rows - 2 * kFastBorder;
  // FAST's own 3-pixel border leaves nothing in a region of 6 pixels or less.
  if (budget <= 0 || region_width <= 6 || region_height <= 6) {
    return;
  }
  const cv::Mat region = image(cv::Rect(kFastBorder, kFastBorder, region_width, region_height));

  // Cells of about kCellSize pixels tiling the region; cell c spans columns
  // [c W / n, (c + 1) W / n) (integer division), and likewise rows.
  const int columns = std::max(1, region_width / kCellSize);
  const int rows = std::max(1, region_height / kCellSize);
  auto cell_begin = [](int cell, int extent, int cells) { return cell * extent / cells; };
  cell_column_of_x_.resize(static_cast<std::size_t>(region_width));
  for (int column = 0; column < columns; ++column) {
    for (int x = cell_begin(column, region_width, columns);
         x < cell_begin(column + 1, region_width, columns); ++x) {
      cell_column_of_x_[x] = column;
    }
  }
  cell_row_of_y_.resize(static_cast<std::size_t>(region_height));
  for (int row = 0; row < rows; ++row) {
    for (int y = cell_begin(row, region_height, rows); y < cell_begin(row + 1, region_height, rows);
         ++y) {
      cell_row_of_y_[y] = row;
    }
  }

  // The initial threshold over the whole region, then the lower one in the cells where it found
  // nothing, each run of such cells along a row in one call (calls cost more than pixels). FAST's
  // 3-pixel border means that a run scanned with 3 pixels of context on each side yields corners
  // inside the run only; non-maximum suppression does not see across the run's edge, as in
  // ORB-SLAM's per-cell scan.
  cv::FAST(region, corners_, options_.ini_th_fast, true, cv::FastFeatureDetector::TYPE_9_16);
  cell_has_strong_corner_.assign(static_cast<std::size_t>(columns * rows), 0);
  for (const cv::KeyPoint& corner : corners_) {
    const int column = cell_column_of_x_[static_cast<std::size_t>(corner.pt.x)];
    const int row = cell_row_of_y_[static_cast<std::size_t>(corner.pt.y)];
    cell_has_strong_corner_[static_cast<std::size_t>(row * columns + column)] = 1;
  }
  constexpr int kFastRadius = 3;
  auto is_empty = [&](int row, int column) {
    return cell_has_strong_corner_[static_cast<std::size_t>(row * columns + column)] == 0;
  };
  for (int row = 0; row < rows; ++row) {
    for (int first = 0; first < columns; ++first) {
      if (!is_empty(row, first)) {
        continue;
      }
      int last = first;
      while (last + 1 < columns && is_empty(row, last + 1)) {
        ++last;
      }
      const int x_begin = std::max(0, cell_begin(first, region_width, columns) - kFastRadius);
      const int x_end =
          std::min(region_width, cell_begin(last + 1, region_width, columns) + kFastRadius);
      const int y_begin = std::max(0, cell_begin(row, region_height, rows) - kFastRadius);
      const int y_end =
          std::min(region_height, cell_begin(row + 1, region_height, rows) + kFastRadius);
      cv::FAST(region(cv::Rect(x_begin, y_begin, x_end - x_begin, y_end - y_begin)), cell_corners_,
               options_.min_th_fast, true, cv::FastFeatureDetector::TYPE_9_16);
      for (cv::KeyPoint& corner : cell_corners_) {
        corner.pt.x += static_cast<float>(x_begin);
        corner.pt.y += static_cast<float>(y_begin);
        corners_.push_back(corner);
      }
      first = last;
    }
  }
  if (corners_.empty()) {
    return;
  }

  *keypoints = DistributeByQuadTree(corners_, static_cast<float>(region_width),
                                    static_cast<float>(region_height), budget);
  const float patch_size = static_cast<float>(kOrbPatchSize) * scale_factors_[level];
  for (cv::KeyPoint& keypoint : *keypoints) {
    keypoint.pt.x += static_cast<float>(kFastBorder);
    keypoint.pt.y += static_cast<float>(kFastBorder);
    keypoint.octave = level;
    keypoint.size = patch_size;
    keypoint.angle = IntensityCentroidAngle(image, keypoint.pt);
  }
}

void OrbExtractor::Extract(const cv::Mat& gray, std::vector<cv::KeyPoint>* keypoints,
                           cv::Mat* descriptors) {
  RGBDS_CHECK(keypoints != nullptr && descriptors != nullptr,
              "ORB extraction: null keypoint or descriptor output");
  RGBDS_CHECK(!gray.empty(), "ORB extraction: the image is empty");
  RGBDS_CHECK(gray.type() == CV_8UC1,
              "ORB extraction: the image ({}x{}) has OpenCV type {}, expected CV_8UC1 (8-bit grey)",
              gray.cols, gray.rows, cv::typeToString(gray.type()));
  BuildPyramid(gray);

  int total = 0;
  for (int level = 0; level < options_.n_levels; ++level) {
    DetectLevel(level, &level_keypoints_[level]);
    total += static_cast<int>(level_keypoints_[level].size());
  }

  keypoints->clear();
  keypoints->reserve(static_cast<std::size_t>(total));
  descriptors->create(total, kOrbDescriptorBytes, CV_8U);
  int row = 0;
  std::array<int, 2 * kBriefTests> sample_offsets{};
  for (int level = 0; level < options_.n_levels; ++level) {
    std::vector<cv::KeyPoint>& level_keypoints = level_keypoints_[level];
    if (level_keypoints.empty()) {
      continue;
    }
    // Smoothing makes the pixel comparisons robust to noise (BRIEF's 7x7, sigma 2).
    cv::Mat& blurred = blurred_levels_[level];
    cv::GaussianBlur(pyramid_[level], blurred, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
    // Level pixel centres map to the input's through the actual resize ratio of each axis,
    // (u + 0.5) * ratio - 0.5, the same telescoping relation for every level whatever its
    // rounding (each level is bilinearly resized from the one above).
    const float ratio_x = static_cast<float>(gray.cols) / static_cast<float>(pyramid_[level].cols);
    const float ratio_y = static_cast<float>(gray.rows) / static_cast<float>(pyramid_[level].rows);
    for (cv::KeyPoint& keypoint : level_keypoints) {
      DescribeKeypoint(blurred, keypoint, &sample_offsets, descriptors->ptr<std::uint8_t>(row++));
      if (level > 0) {
        keypoint.pt.x = (keypoint.pt.x + 0.5f) * ratio_x - 0.5f;
        keypoint.pt.y = (keypoint.pt.y + 0.5f) * ratio_y - 0.5f;
      }
      keypoints->push_back(keypoint);
    }
  }
}

}  // namespace rgbds::features

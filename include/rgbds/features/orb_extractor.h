#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/core/settings.h"

namespace rgbds::features {

// ORB extraction with an even spread of keypoints (ORB-SLAM's scheme, not cv::ORB's): FAST on an
// image pyramid, per-level keypoint budgets in geometric progression (ORB-SLAM's, ratio 1 /
// scale_factor), cells re-scanned with the lower threshold where the initial one finds nothing, a
// quad-tree distribution that keeps the strongest corner of each node, orientation by intensity
// centroid, steered 256-bit BRIEF.
struct OrbExtractorOptions {
  int n_features = 1000;      // ORBextractor.nFeatures: keypoints over all levels
  double scale_factor = 1.2;  // ORBextractor.scaleFactor: between consecutive pyramid levels
  int n_levels = 8;           // ORBextractor.nLevels
  int ini_th_fast = 20;       // ORBextractor.iniThFAST: FAST threshold tried first in a cell
  int min_th_fast = 7;        // ORBextractor.minThFAST: used where a cell finds nothing at ini

  static OrbExtractorOptions FromSettings(const OrbOptions& orb);
  // Throws rgbds::Error naming the field and the accepted range.
  void Check() const;
};

// Descriptor rows are 32 bytes (256 bits).
constexpr int kOrbDescriptorBytes = 32;

// Not thread-safe (it keeps its pyramid buffers between calls): one extractor per thread.
class OrbExtractor {
 public:
  explicit OrbExtractor(const OrbExtractorOptions& options);

  // Extracts keypoints from an 8-bit single-channel image. Keypoints are in level-0 pixel
  // coordinates of `gray` (distorted: undistort with UndistortKeypoints), with `angle` in degrees
  // [0, 360), `octave` = pyramid level, `response` = FAST score and `size` = the patch diameter at
  // level 0. `descriptors` gets one CV_8U row of kOrbDescriptorBytes per keypoint. Throws
  // rgbds::Error for an empty image or one of another type. An image without texture gives no
  // keypoints (not an error).
  void Extract(const cv::Mat& gray, std::vector<cv::KeyPoint>* keypoints, cv::Mat* descriptors);

  const OrbExtractorOptions& options() const { return options_; }
  int levels() const { return options_.n_levels; }
  // scale_factors()[l] = scale_factor^l; level_sigma2()[l] = its square (the variance of a
  // keypoint's position at that level, in level-0 pixels squared); inverse_* their inverses.
  const std::vector<float>& scale_factors() const { return scale_factors_; }
  const std::vector<float>& inverse_scale_factors() const { return inverse_scale_factors_; }
  const std::vector<float>& level_sigma2() const { return level_sigma2_; }
  const std::vector<float>& inverse_level_sigma2() const { return inverse_level_sigma2_; }
  // The pyramid of the last Extract call (level 0 = the input).
  const std::vector<cv::Mat>& pyramid() const { return pyramid_; }

 private:
  void BuildPyramid(const cv::Mat& gray);
  // FAST corners of one level, filtered per cell and distributed to the level's budget, with
  // their orientation, in that level's pixel coordinates.
  void DetectLevel(int level, std::vector<cv::KeyPoint>* keypoints);

  OrbExtractorOptions options_;
  std::vector<float> scale_factors_;
  std::vector<float> inverse_scale_factors_;
  std::vector<float> level_sigma2_;
  std::vector<float> inverse_level_sigma2_;
  std::vector<int> features_per_level_;
  std::vector<cv::Mat> pyramid_;
  // Buffers kept between calls so that a frame allocates nothing once the sizes are stable.
  std::vector<std::vector<cv::KeyPoint>> level_keypoints_;
  std::vector<cv::KeyPoint> corners_;
  std::vector<cv::KeyPoint> cell_corners_;
  std::vector<unsigned char> cell_has_strong_corner_;
  std::vector<int> cell_column_of_x_;
  std::vector<int> cell_row_of_y_;
  std::vector<cv::Mat> blurred_levels_;  // one per level, so that no frame reallocates them
};

}  // namespace rgbds::features

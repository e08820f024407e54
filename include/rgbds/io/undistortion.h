#pragma once

// Lens undistortion of whole images for the dense parts of the system (Gaussian mapping and its
// evaluation), which render with an ideal pinhole: the tracker keeps its distorted images and
// undistorts keypoints instead (features/feature_matching.h).

#include <cstddef>

#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"

namespace rgbds {

// The images of a distorted camera resampled into its undistorted twin: the same size and
// intrinsics, no distortion. Undistorted pixel p samples the source image at camera.Distort(p);
// the map is computed once. Colour is sampled bilinearly; depth and labels by nearest neighbour
// (never blended across a depth edge or between classes). Pixels whose source lies outside the
// image are invalid: black colour, depth 0 (no measurement), label 0 (void), and 0 in mask().
class Undistorter {
 public:
  explicit Undistorter(const PinholeCamera& distorted);

  const PinholeCamera& distorted_camera() const { return distorted_; }
  // The pinhole the undistorted images belong to (the distorted camera without distortion).
  const PinholeCamera& camera() const { return undistorted_; }
  // CV_8UC1, 255 where an undistorted pixel has a source inside the image (for colour, all four
  // bilinear neighbours), 0 elsewhere.
  const cv::Mat& mask() const { return mask_; }
  std::size_t valid_pixels() const { return valid_pixels_; }

  // Bilinear, for CV_8UC3 / CV_32FC3 colour (or any image whose values may be blended).
  cv::Mat Colour(const cv::Mat& image) const;
  // Nearest neighbour, for depth (CV_32FC1, CV_16UC1), class ids (CV_16UC1) and semantic colour
  // images whose colours name classes.
  cv::Mat Nearest(const cv::Mat& image) const;

 private:
  void CheckSize(const cv::Mat& image, const char* what) const;

  PinholeCamera distorted_;
  PinholeCamera undistorted_;
  cv::Mat map_x_, map_y_;  // CV_32FC1 source coordinates
  cv::Mat mask_;
  std::size_t valid_pixels_ = 0;
};

}  // namespace rgbds

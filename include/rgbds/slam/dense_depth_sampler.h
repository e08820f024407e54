#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/slam/optim/dense_depth_alignment.h"

namespace rgbds::slam {

// Turns a raw depth image into the subsampled, undistorted level the dense depth term works on.
// Each level pixel averages the f x f block of undistorted pixels it covers (f = 2^level; each
// undistorted pixel reads its raw pixel by nearest neighbour, never blending depths) over the
// values within 3 sigma of the noise model of the block's median, so that flying pixels and the
// minority side of a depth discontinuity are left out. A block has no point when fewer than half
// of its pixels have depth or when the values near the median are not a strict majority of those
// (a block split evenly between two surfaces). The table of source pixels is computed once per
// camera.
class DenseDepthSampler {
 public:
  DenseDepthSampler(const PinholeCamera& camera, int level, const DepthNoiseModel& noise);

  // Points only (the source side of the term). `depth`: CV_32FC1 metres, 0 = missing, the
  // camera's size; an empty image gives a level without points.
  DenseDepthLevel Sample(const cv::Mat& depth) const;
  // Adds unit normals (the reference side): from the cross product of central differences,
  // oriented towards the camera; none where a neighbour is missing or jumps in depth.
  void AddNormals(DenseDepthLevel* level) const;

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  PinholeCamera camera_;
  DepthNoiseModel noise_;
  int factor_ = 4;
  int width_ = 0;
  int height_ = 0;
  double fx_ = 0.0, fy_ = 0.0, cx_ = 0.0, cy_ = 0.0;
  // For level pixel k, sources_[k * factor^2 + s] is the raw pixel index of its s-th
  // undistorted pixel, or -1 outside the raw image.
  std::vector<std::int32_t> sources_;
};

}  // namespace rgbds::slam

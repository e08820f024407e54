#pragma once

#include <Eigen/Core>

namespace rgbds::slam {

// Intrinsics of the RGB-D camera as ORB-SLAM models it: a pinhole on undistorted pixels plus a
// virtual right camera at baseline b, so a keypoint with depth z has u_right = u - bf / z and its
// depth enters the costs as a third (horizontal disparity) residual in pixels.
struct RgbdIntrinsics {
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  double bf = 0.0;  // Stereo.b (metres) * fx
  // Throws rgbds::Error unless fx, fy > 0, bf >= 0 and every field is finite.
  void Check() const;
};

// 95 % chi-square quantiles with 2 and 3 degrees of freedom: the outlier thresholds of a
// monocular (u, v) and an RGB-D (u, v, u_right) residual weighted by its information.
constexpr double kChi2Mono = 5.991;
constexpr double kChi2Rgbd = 7.815;

}  // namespace rgbds::slam

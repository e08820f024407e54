#pragma once

#include <string>

#include <Eigen/Core>

namespace rgbds {

// Brown-Conrady radial-tangential distortion (OpenCV's k1 k2 p1 p2 k3 model).
struct Distortion {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;

  bool IsZero() const { return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0; }
};

// Pinhole camera with separate fx and fy and an arbitrary principal point.
//
// Pixel convention (OpenCV's): the centre of pixel (u, v) has integer coordinates, so
// u = fx * x / z + cx. Scaling an image by s maps pixel centres as u' = s * (u + 0.5) - 0.5,
// which is what Scaled() applies to the intrinsics (pyramid levels, rescaled inputs).
class PinholeCamera {
 public:
  PinholeCamera() = default;
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                const Distortion& distortion = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }
  Eigen::Matrix3d K() const;

  // Throws rgbds::Error (naming `context`) unless the size and focal lengths are positive and
  // every value is finite.
  void Check(const std::string& context) const;

  // Projection of a point in camera coordinates onto the undistorted image plane (z must be > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_cam) const;
  // The point at depth z (along the optical axis, not the ray) through undistorted pixel (u, v).
  Eigen::Vector3d BackProject(const Eigen::Vector2d& pixel, double depth) const;
  bool IsInside(const Eigen::Vector2d& pixel, double border = 0.0) const;

  // Applies / removes the lens distortion on pixel coordinates. Undistort iterates to 1e-10 px.
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted_pixel) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted_pixel) const;

  // The camera of this image resized to new_width x new_height (distortion coefficients are
  // dimensionless and unchanged).
  PinholeCamera Resized(int new_width, int new_height) const;
  // Pyramid level `level` with a factor `scale_per_level` (e.g. 0.5) between levels.
  PinholeCamera PyramidLevel(int level, double scale_per_level = 0.5) const;

 private:
  int width_ = 0;
  int height_ = 0;
  double fx_ = 0.0;
  double fy_ = 0.0;
  double cx_ = 0.0;
  double cy_ = 0.0;
  Distortion distortion_;
};

}  // namespace rgbds

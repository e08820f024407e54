#include "rgbds/core/camera.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "rgbds/core/error.h"

namespace rgbds {

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                             const Distortion& distortion)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx_, 0.0, cx_, 0.0, fy_, cy_, 0.0, 0.0, 1.0;
  return k;
}

void PinholeCamera::Check(const std::string& context) const {
  RGBDS_CHECK(width_ > 0 && height_ > 0,
              "{}: camera size is {}x{}, expected positive width and height", context, width_,
              height_);
  RGBDS_CHECK(std::isfinite(fx_) && fx_ > 0.0, "{}: fx is {}, expected a positive focal length",
              context, fx_);
  RGBDS_CHECK(std::isfinite(fy_) && fy_ > 0.0, "{}: fy is {}, expected a positive focal length",
              context, fy_);
  RGBDS_CHECK(std::isfinite(cx_) && std::isfinite(cy_),
              "{}: principal point is ({}, {}), expected finite values", context, cx_, cy_);
  const Distortion& d = distortion_;
  RGBDS_CHECK(std::isfinite(d.k1) && std::isfinite(d.k2) && std::isfinite(d.p1) &&
                  std::isfinite(d.p2) && std::isfinite(d.k3),
              "{}: distortion coefficients must be finite", context);
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p_cam) const {
  return {fx_ * p_cam.x() / p_cam.z() + cx_, fy_ * p_cam.y() / p_cam.z() + cy_};
}

Eigen::Vector3d PinholeCamera::BackProject(const Eigen::Vector2d& pixel, double depth) const {
  return {(pixel.x() - cx_) / fx_ * depth, (pixel.y() - cy_) / fy_ * depth, depth};
}

bool PinholeCamera::IsInside(const Eigen::Vector2d& pixel, double border) const {
  return pixel.x() >= border - 0.5 && pixel.y() >= border - 0.5 &&
         pixel.x() < width_ - 0.5 - border && pixel.y() < height_ - 0.5 - border;
}

namespace {

// Distortion on normalised coordinates.
Eigen::Vector2d DistortNormalized(const Distortion& d, const Eigen::Vector2d& xy) {
  const double x = xy.x();
  const double y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

}  // namespace

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& undistorted_pixel) const {
  if (distortion_.IsZero()) return undistorted_pixel;
  const Eigen::Vector2d xy((undistorted_pixel.x() - cx_) / fx_,
                           (undistorted_pixel.y() - cy_) / fy_);
  const Eigen::Vector2d distorted = DistortNormalized(distortion_, xy);
  return {fx_ * distorted.x() + cx_, fy_ * distorted.y() + cy_};
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& distorted_pixel) const {
  if (distortion_.IsZero()) return distorted_pixel;
  const Eigen::Vector2d target((distorted_pixel.x() - cx_) / fx_,
                               (distorted_pixel.y() - cy_) / fy_);
  // Gauss-Newton on f(xy) = distort(xy) - target with a numeric Jacobian; converges in a few
  // iterations for the mild distortions of RGB-D cameras.
  Eigen::Vector2d xy = target;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Vector2d residual = DistortNormalized(distortion_, xy) - target;
    if (residual.squaredNorm() < 1e-24) break;
    constexpr double kStep = 1e-7;
    Eigen::Matrix2d jacobian;
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector2d shifted = xy;
      shifted[axis] += kStep;
      jacobian.col(axis) = (DistortNormalized(distortion_, shifted) - target - residual) / kStep;
    }
    xy -= jacobian.inverse() * residual;
  }
  return {fx_ * xy.x() + cx_, fy_ * xy.y() + cy_};
}

PinholeCamera PinholeCamera::Resized(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width_;
  const double sy = static_cast<double>(new_height) / height_;
  return PinholeCamera(new_width, new_height, fx_ * sx, fy_ * sy, sx * (cx_ + 0.5) - 0.5,
                       sy * (cy_ + 0.5) - 0.5, distortion_);
}

PinholeCamera PinholeCamera::PyramidLevel(int level, double scale_per_level) const {
  const double scale = std::pow(scale_per_level, level);
  const int new_width = std::max(1, static_cast<int>(std::lround(width_ * scale)));
  const int new_height = std::max(1, static_cast<int>(std::lround(height_ * scale)));
  return Resized(new_width, new_height);
}

}  // namespace rgbds

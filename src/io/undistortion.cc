#include "rgbds/io/undistortion.h"

#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"

namespace rgbds {

Undistorter::Undistorter(const PinholeCamera& distorted)
    : distorted_(distorted),
      undistorted_(distorted.width(), distorted.height(), distorted.fx(), distorted.fy(),
                   distorted.cx(), distorted.cy()) {
  distorted.Check("undistortion");
  const int width = distorted.width(), height = distorted.height();
  map_x_.create(height, width, CV_32FC1);
  map_y_.create(height, width, CV_32FC1);
  mask_.create(height, width, CV_8UC1);
  valid_pixels_ = 0;
  for (int v = 0; v < height; ++v) {
    float* map_x = map_x_.ptr<float>(v);
    float* map_y = map_y_.ptr<float>(v);
    std::uint8_t* mask = mask_.ptr<std::uint8_t>(v);
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector2d source = distorted.Distort(Eigen::Vector2d(u, v));
      map_x[u] = static_cast<float>(source.x());
      map_y[u] = static_cast<float>(source.y());
      // Inside for bilinear sampling: all four neighbours are pixels of the image.
      const bool inside = source.x() >= 0.0 && source.y() >= 0.0 && source.x() <= width - 1.0 &&
                          source.y() <= height - 1.0;
      mask[u] = inside ? 255 : 0;
      if (inside) ++valid_pixels_;
    }
  }
}

void Undistorter::CheckSize(const cv::Mat& image, const char* what) const {
  RGBDS_CHECK(image.cols == distorted_.width() && image.rows == distorted_.height(),
              "undistortion: the {} image is {}x{}, expected the camera's {}x{}", what, image.cols,
              image.rows, distorted_.width(), distorted_.height());
}

cv::Mat Undistorter::Colour(const cv::Mat& image) const {
  if (image.empty()) return image;
  CheckSize(image, "colour");
  cv::Mat out;
  cv::remap(image, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  out.setTo(cv::Scalar::all(0), mask_ == 0);
  return out;
}

cv::Mat Undistorter::Nearest(const cv::Mat& image) const {
  if (image.empty()) return image;
  CheckSize(image, "depth or label");
  cv::Mat out;
  cv::remap(image, out, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  out.setTo(cv::Scalar::all(0), mask_ == 0);
  return out;
}

}  // namespace rgbds

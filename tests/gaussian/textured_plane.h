#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

#include "rgbds/gaussian/image_pyramid.h"

namespace rgbds::test {

// A width x height view of a textured fronto-parallel plane at `depth` metres: smooth colour
// ramps plus a checkerboard of 8-pixel squares (shifted by `phase` squares), semantic colour red
// on the left half and blue on the right. With `slope` > 0 the depth grows by `slope` metres per
// pixel in row-major order (no two pixels at the same depth).
inline ImagePyramidInput TexturedPlane(int width, int height, float depth, float slope = 0.0f,
                                       int phase = 0) {
  ImagePyramidInput images;
  images.rgb = cv::Mat(height, width, CV_8UC3);
  images.depth = cv::Mat(height, width, CV_32FC1, cv::Scalar(depth));
  images.semantic_rgb = cv::Mat(height, width, CV_8UC3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      images.depth.at<float>(v, u) += slope * (v * width + u);
      const bool dark = ((u / 8) + (v / 8) + phase) % 2 == 0;
      images.rgb.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<std::uint8_t>(40 + 3 * u), static_cast<std::uint8_t>(40 + 4 * v),
                    static_cast<std::uint8_t>(dark ? 40 : 200));
      images.semantic_rgb.at<cv::Vec3b>(v, u) =
          u < width / 2 ? cv::Vec3b(255, 0, 0) : cv::Vec3b(0, 0, 255);
    }
  }
  return images;
}

}  // namespace rgbds::test

#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace rgbds::test {

// A width x height CV_8UC3 image of uniform random bytes, the same for the same seed.
inline cv::Mat RandomImage(int width, int height, std::uint64_t seed) {
  cv::Mat image(height, width, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

}  // namespace rgbds::test

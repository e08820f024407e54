#include "rgbds/gaussian/render_images.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "rgbds/core/error.h"
#include "rgbds/io/exr_io.h"
#include "rgbds/io/image_io.h"

namespace rgbds {

cv::Mat NormalisedDepthMetres(const RenderOutput& output, float min_alpha) {
  const FloatImage& depth = output.depth;
  const FloatImage& alpha = output.alpha;
  RGBDS_CHECK(depth.channels == 1 && alpha.channels == 1 && depth.width == alpha.width &&
                  depth.height == alpha.height,
              "render output: depth is {}x{}x{} and alpha {}x{}x{}, expected two single-channel "
              "images of one size",
              depth.width, depth.height, depth.channels, alpha.width, alpha.height, alpha.channels);
  cv::Mat metres(depth.height, depth.width, CV_32FC1);
  for (int y = 0; y < depth.height; ++y) {
    float* row = metres.ptr<float>(y);
    for (int x = 0; x < depth.width; ++x) {
      const float a = alpha.at(0, y, x);
      row[x] = a > min_alpha ? depth.at(0, y, x) / a : 0.0f;
    }
  }
  return metres;
}

cv::Mat ToRgb8(const FloatImage& planar_rgb) {
  RGBDS_CHECK(planar_rgb.channels == 3, "render output: colour image has {} channels, expected 3",
              planar_rgb.channels);
  cv::Mat rgb(planar_rgb.height, planar_rgb.width, CV_8UC3);
  for (int y = 0; y < planar_rgb.height; ++y) {
    auto* row = rgb.ptr<cv::Vec3b>(y);
    for (int x = 0; x < planar_rgb.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        const float value = planar_rgb.at(c, y, x);
        const float clamped = std::isfinite(value) ? std::clamp(value, 0.0f, 1.0f) : 0.0f;
        row[x][c] = static_cast<unsigned char>(std::lround(clamped * 255.0f));
      }
    }
  }
  return rgb;
}

void WriteRenderedFrame(const std::filesystem::path& folder, std::size_t index,
                        const RenderOutput& output, double depth_factor,
                        const RenderedFiles& files) {
  const std::string suffix = fmt::format("_{}", index);
  const cv::Mat depth = NormalisedDepthMetres(output);
  WriteRgbImage(folder / ("rgb" + suffix + ".png"), ToRgb8(output.rgb));
  WriteDepthImage(folder / ("depth" + suffix + ".png"), depth, depth_factor);
  if (files.depth_exr) WriteFloatExr(folder / ("depth" + suffix + ".exr"), depth);
  if (files.semantic)
    WriteRgbImage(folder / ("semantic" + suffix + ".png"), ToRgb8(output.semantic));
}

}  // namespace rgbds

#pragma once

#include <cstddef>
#include <vector>

namespace rgbds {

// A float image stored planar, [channels, height, width] (channel c, row y, column x at
// data[(c * height + y) * width + x]): each channel is one unit-stride plane, which the
// rasterizer, the losses and the pyramid all process row by row.
struct FloatImage {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<float> data;

  FloatImage() = default;
  FloatImage(int width_, int height_, int channels_, float value = 0.0f)
      : width(width_),
        height(height_),
        channels(channels_),
        data(static_cast<std::size_t>(width_) * height_ * channels_, value) {}

  bool empty() const { return data.empty(); }
  std::size_t plane_size() const { return static_cast<std::size_t>(width) * height; }
  float* plane(int channel) { return data.data() + channel * plane_size(); }
  const float* plane(int channel) const { return data.data() + channel * plane_size(); }
  float& at(int channel, int y, int x) { return data[(channel * height + y) * width + x]; }
  float at(int channel, int y, int x) const { return data[(channel * height + y) * width + x]; }
  // Resizes (reusing the allocation when it is large enough) and fills with `value`.
  void Reset(int width_, int height_, int channels_, float value = 0.0f) {
    width = width_;
    height = height_;
    channels = channels_;
    data.assign(static_cast<std::size_t>(width_) * height_ * channels_, value);
  }
  // Resizes without filling (new elements are zero, kept ones keep their values): for buffers
  // that are overwritten whole.
  void Resize(int width_, int height_, int channels_) {
    width = width_;
    height = height_;
    channels = channels_;
    data.resize(static_cast<std::size_t>(width_) * height_ * channels_);
  }
};

}  // namespace rgbds

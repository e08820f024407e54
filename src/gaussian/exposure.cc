#include "rgbds/gaussian/exposure.h"

#include <cmath>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// Adam's moment decays for the six exposure parameters (the 3DGS defaults).
constexpr double kBeta1 = 0.9;
constexpr double kBeta2 = 0.999;
constexpr double kEpsilon = 1e-8;
// A gain stays positive and finite whatever the images do.
constexpr float kMinGain = 0.1f;
constexpr float kMaxGain = 10.0f;

}  // namespace

ExposureMode ParseExposureMode(const std::string& name, const std::string& context) {
  if (name == "off") return ExposureMode::kOff;
  if (name == "global") return ExposureMode::kGlobal;
  if (name == "channel") return ExposureMode::kPerChannel;
  ThrowError("{} is '{}', expected off, global or channel", context, name);
}

const char* ExposureModeName(ExposureMode mode) {
  switch (mode) {
    case ExposureMode::kOff:
      return "off";
    case ExposureMode::kGlobal:
      return "global";
    case ExposureMode::kPerChannel:
      return "channel";
  }
  return "off";
}

void ExposureOptions::Check() const {
  RGBDS_CHECK(std::isfinite(learning_rate) && learning_rate > 0.0f,
              "ExposureOptions.learning_rate is {}, expected a finite rate > 0", learning_rate);
  RGBDS_CHECK(std::isfinite(regularization) && regularization >= 0.0f,
              "ExposureOptions.regularization is {}, expected a finite weight >= 0",
              regularization);
}

bool Exposure::IsIdentity() const {
  for (int c = 0; c < 3; ++c) {
    if (gain[c] != 1.0f || bias[c] != 0.0f) return false;
  }
  return true;
}

void Exposure::Apply(FloatImage* rgb) const {
  RGBDS_CHECK(rgb != nullptr && rgb->channels == 3, "exposure: expected a 3-channel image");
  if (IsIdentity()) return;
  const std::size_t plane = rgb->plane_size();
  for (int c = 0; c < 3; ++c) {
    float* values = rgb->plane(c);
    const float g = gain[c], b = bias[c];
    for (std::size_t p = 0; p < plane; ++p) values[p] = std::fma(g, values[p], b);
  }
}

void StepExposure(const ExposureOptions& options, const FloatImage& raw_rgb, FloatImage* gradient,
                  Exposure* exposure) {
  if (options.mode == ExposureMode::kOff) return;
  RGBDS_CHECK(gradient != nullptr && exposure != nullptr, "exposure step: null argument");
  RGBDS_CHECK(raw_rgb.channels == 3 && gradient->channels == 3 &&
                  raw_rgb.width == gradient->width && raw_rgb.height == gradient->height,
              "exposure step: the render is {}x{}x{} and its gradient {}x{}x{}, expected two "
              "3-channel images of one size",
              raw_rgb.channels, raw_rgb.width, raw_rgb.height, gradient->channels, gradient->width,
              gradient->height);
  // d/d gain_c = sum_p g_c(p) raw_c(p), d/d bias_c = sum_p g_c(p), in double.
  double d_gain[3] = {0.0, 0.0, 0.0}, d_bias[3] = {0.0, 0.0, 0.0};
  const std::size_t plane = raw_rgb.plane_size();
  for (int c = 0; c < 3; ++c) {
    const float* g = gradient->plane(c);
    const float* raw = raw_rgb.plane(c);
    double sum_gain = 0.0, sum_bias = 0.0;
    for (std::size_t p = 0; p < plane; ++p) {
      sum_gain += static_cast<double>(g[p]) * raw[p];
      sum_bias += g[p];
    }
    d_gain[c] = sum_gain;
    d_bias[c] = sum_bias;
  }
  // The rasterizer's gradient: through rgb' = gain rgb + bias.
  for (int c = 0; c < 3; ++c) {
    float* g = gradient->plane(c);
    const float scale = exposure->gain[c];
    for (std::size_t p = 0; p < plane; ++p) g[p] *= scale;
  }
  if (options.mode == ExposureMode::kGlobal) {
    const double gain_sum = d_gain[0] + d_gain[1] + d_gain[2];
    const double bias_sum = d_bias[0] + d_bias[1] + d_bias[2];
    for (int c = 0; c < 3; ++c) {
      d_gain[c] = gain_sum;
      d_bias[c] = bias_sum;
    }
  }
  double parameter_gradient[6];
  for (int c = 0; c < 3; ++c) {
    parameter_gradient[c] = d_gain[c] + 2.0 * options.regularization * (exposure->gain[c] - 1.0);
    parameter_gradient[3 + c] = d_bias[c] + 2.0 * options.regularization * exposure->bias[c];
  }
  ++exposure->steps;
  const double correction1 = 1.0 - std::pow(kBeta1, static_cast<double>(exposure->steps));
  const double correction2 = 1.0 - std::pow(kBeta2, static_cast<double>(exposure->steps));
  double step[6];
  for (int k = 0; k < 6; ++k) {
    const double g = parameter_gradient[k];
    const double m = kBeta1 * exposure->first[k] + (1.0 - kBeta1) * g;
    const double v = kBeta2 * exposure->second[k] + (1.0 - kBeta2) * g * g;
    exposure->first[k] = static_cast<float>(m);
    exposure->second[k] = static_cast<float>(v);
    step[k] = options.learning_rate * (m / correction1) / (std::sqrt(v / correction2) + kEpsilon);
  }
  for (int c = 0; c < 3; ++c) {
    // In global mode the three channels see the same gradient and moments, so they stay equal.
    const float gain = static_cast<float>(exposure->gain[c] - step[c]);
    exposure->gain[c] = std::fmin(kMaxGain, std::fmax(kMinGain, gain));
    exposure->bias[c] = static_cast<float>(exposure->bias[c] - step[3 + c]);
  }
}

}  // namespace rgbds

#pragma once

// Exposure compensation: a per-keyframe affine colour transform, optimised with the map.
//
// A camera with auto-exposure (the Kinect of TUM RGB-D) records the same surface brighter in one
// frame than in the next. Each keyframe gets rgb' = gain * rgb + bias applied to the rendered
// colour before the loss compares it with that keyframe's image, so the Gaussians keep the
// surface's colour and the keyframe its exposure. kGlobal: one gain and one bias for all three
// channels; kPerChannel: one each per channel. Both are pulled towards the identity by
// `regularization` * (sum (gain - 1)^2 + sum bias^2), which also fixes the gauge (a gain common
// to every keyframe would otherwise trade against the Gaussians' colours). The parameters are
// stepped with Adam at `learning_rate` after each iteration on their keyframe.

#include <array>
#include <string>

#include "rgbds/gaussian/float_image.h"

namespace rgbds {

enum class ExposureMode { kOff, kGlobal, kPerChannel };

// "off", "global", "channel"; throws rgbds::Error naming `context` and the value otherwise.
ExposureMode ParseExposureMode(const std::string& name, const std::string& context);
const char* ExposureModeName(ExposureMode mode);

struct ExposureOptions {
  ExposureMode mode = ExposureMode::kOff;
  float learning_rate = 2e-3f;
  float regularization = 1e-3f;

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// One keyframe's transform and its optimiser state (index 0..2 gains, 3..5 biases).
struct Exposure {
  std::array<float, 3> gain{1.0f, 1.0f, 1.0f};
  std::array<float, 3> bias{0.0f, 0.0f, 0.0f};
  std::array<float, 6> first{};   // Adam first moments
  std::array<float, 6> second{};  // Adam second moments
  long long steps = 0;

  bool IsIdentity() const;
  // rgb [3, H, W] <- gain * rgb + bias, per channel.
  void Apply(FloatImage* rgb) const;
};

// One optimiser step of `exposure` after an iteration on its keyframe: `raw_rgb` is the render
// before the transform, `gradient` dL/d(transformed render) [3, H, W]. The gradient of the
// regularised loss with respect to gain and bias is formed and stepped, and `gradient` becomes
// dL/d(raw render) (times the gain the render was transformed with) for the rasterizer. A no-op
// for ExposureMode::kOff.
void StepExposure(const ExposureOptions& options, const FloatImage& raw_rgb, FloatImage* gradient,
                  Exposure* exposure);

}  // namespace rgbds

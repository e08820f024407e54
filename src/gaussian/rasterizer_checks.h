#pragma once

// Input checks every rasterizer back-end applies (rasterizer_interface.cc).

#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// Throws rgbds::Error when the model's arrays disagree with its size and SH degree, or it holds
// 2^31 Gaussians or more.
void CheckModel(const GaussianModel& model);
// Throws rgbds::Error when an array of `gradients` is not sized for `model` (ResetFor), so that
// Backward() fails before it has added anything.
void CheckGradients(const GaussianModel& model, const GaussianGradients& gradients);
// Throws rgbds::Error when a non-empty gradient image is not channels x width x height.
void CheckGradientImage(const FloatImage& image, int channels, const char* name, int width,
                        int height);

}  // namespace rgbds

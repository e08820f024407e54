#pragma once

#include <cstddef>
#include <filesystem>

#include <opencv2/core.hpp>

#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// Conversions of a rasterizer's planar float output into the image files of a render.

// Accumulated alpha above which a pixel's depth is reported: below it the pixel is mostly
// background, and expected depth / alpha would be an extrapolation from a faint fringe.
inline constexpr float kRenderedDepthMinAlpha = 0.5f;

// The depth image of a render as CV_32FC1 metres: the expected depth normalised by the accumulated
// alpha (depth / alpha, the mean depth of the composited Gaussians) where alpha > `min_alpha`,
// and 0 (missing, as in sensor depth images) elsewhere.
cv::Mat NormalisedDepthMetres(const RenderOutput& output, float min_alpha = kRenderedDepthMinAlpha);

// A [3, H, W] planar image with values in [0, 1] as CV_8UC3 RGB: clamped to [0, 1] and rounded
// to the nearest of 0..255 (non-finite values become 0).
cv::Mat ToRgb8(const FloatImage& planar_rgb);

// Which of the optional files WriteRenderedFrame writes.
struct RenderedFiles {
  // depth_<index>.exr: float depth, 1.1 MB a frame at 640x480 (half a run folder's renders);
  // the 16-bit PNG holds the same depth to 1 / depth_factor m, which is what `eval` needs.
  bool depth_exr = false;
  // semantic_<index>.png: where the map holds semantics.
  bool semantic = true;
};

// Writes frame `index` of a render into `folder` (which must exist):
//   rgb_<index>.png       the colour image, 8-bit RGB
//   depth_<index>.png     NormalisedDepthMetres as 16-bit, `depth_factor` per metre (0 = none)
//   depth_<index>.exr     with files.depth_exr: the same depth as float32 metres (no
//                         quantisation, no range limit)
//   semantic_<index>.png  with files.semantic: the semantic colour (alpha-weighted, black where
//                         nothing is rendered)
// Files of the same names are overwritten. Throws rgbds::Error naming a file that cannot be
// written.
void WriteRenderedFrame(const std::filesystem::path& folder, std::size_t index,
                        const RenderOutput& output, double depth_factor,
                        const RenderedFiles& files = {});

}  // namespace rgbds

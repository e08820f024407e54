#pragma once

// The view of a RenderView as both rasterizer back-ends project with it (host side).

#include "rasterizer_math.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::raster {

// Rotation and translation of view.T_cam_world, the camera centre, the intrinsics and the
// options' depth range, in double.
ViewGeometry<double> MakeViewGeometry(const RenderView& view, const RasterizerOptions& options);

}  // namespace rgbds::raster

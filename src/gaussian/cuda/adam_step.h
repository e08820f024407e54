#pragma once

// Host-side builders of optimizer_kernels.h's arguments from the CPU types. They run the CPU's
// own code (AdamOptimizer's rates, its double-precision bias corrections, the float conversions
// of AccumulateDensifyStatistics), so that the device kernels start from the very scalars the CPU
// loops use. Host only: this header pulls Eigen through the CPU headers, optimizer_kernels.h does
// not.

#include "optimizer_kernels.h"
#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::cuda {

// The scalars of AdamOptimizer::Step for step `next_step` (the step count after it: 1 for the
// first step, so the position rate is scene_extent * position(next_step - 1)). skip[s] is true
// where the CPU's gradient array of slot s would be empty. Throws rgbds::Error for invalid
// options or next_step < 1.
DeviceAdamStep MakeDeviceAdamStep(const AdamOptions& options, long long next_step,
                                  const bool skip[kAdamSlotCount]);

// The view of AccumulateDensifyStatistics in float, converted as the CPU converts it.
DensifyView MakeDensifyView(const RenderView& view);

}  // namespace rgbds::cuda

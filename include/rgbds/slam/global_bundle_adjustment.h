#pragma once

#include <atomic>
#include <vector>

#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"

namespace rgbds::slam {

struct GlobalBundleAdjustmentResult {
  int keyframes = 0;
  int points = 0;
  int observations = 0;
  BundleAdjustmentResult solve;
  std::vector<KeyFramePoseUpdate> updates;  // every keyframe moved, for GaussianMapping
};

// Bundle adjustment over every keyframe and map point of the map (the first keyframe fixed),
// e.g. once the sequence has ended. Copies the problem out under a read lock, solves without the
// lock and writes poses and points back (dropping the outlier observations) under a write lock.
GlobalBundleAdjustmentResult GlobalBundleAdjustment(Map* map,
                                                    const BundleAdjustmentOptions& options);

}  // namespace rgbds::slam

#pragma once

#include <vector>

#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"

namespace rgbds::slam {

struct GlobalBundleAdjustmentResult {
  int keyframes = 0;
  int points = 0;
  int observations = 0;
  BundleAdjustmentResult solve;             // solve.aborted: nothing was applied
  std::vector<KeyFramePoseUpdate> updates;  // every keyframe moved, for GaussianMapping
};

// Bundle adjustment over every keyframe and map point of the map (the first keyframe fixed):
// after a loop closure, in the background, and once the sequence has ended. Copies the problem
// out under a read lock and solves without the lock (options.abort stops it: a new loop). The
// result is then applied with local mapping paused (`control`, may be null) under the write
// lock: the solved poses and points, and for the keyframes and points created while it ran
// (not in the problem), the correction of their spanning-tree parent / reference keyframe, so
// that the whole map moves consistently.
GlobalBundleAdjustmentResult GlobalBundleAdjustment(Map* map,
                                                    const BundleAdjustmentOptions& options,
                                                    LocalMappingControl* control = nullptr);

}  // namespace rgbds::slam

#include "rgbds/slam/global_bundle_adjustment.h"

#include "bundle_window.h"

namespace rgbds::slam {

GlobalBundleAdjustmentResult GlobalBundleAdjustment(Map* map,
                                                    const BundleAdjustmentOptions& options) {
  GlobalBundleAdjustmentResult result;
  BundleWindow window;
  RgbdIntrinsics intrinsics;
  {
    const Map::ReadLock lock = map->LockForReading();
    const std::vector<KeyFrame*> keyframes = map->KeyFrames();
    if (keyframes.size() < 2) return result;
    intrinsics = keyframes.front()->calibration->intrinsics;
    window = MakeBundleWindow(*map, keyframes, {}, map->MapPoints());
  }
  result.keyframes = static_cast<int>(window.keyframes.size());
  result.points = static_cast<int>(window.points.size());
  result.observations = static_cast<int>(window.problem.observations.size());
  result.solve = LocalBundleAdjustment(intrinsics, &window.problem, options);
  Map::WriteLock lock = map->LockForWriting();
  result.updates = ApplyBundleWindow(window, map, lock);
  return result;
}

}  // namespace rgbds::slam

#include "rgbds/slam/global_bundle_adjustment.h"

#include <unordered_map>
#include <utility>

#include "bundle_window.h"

namespace rgbds::slam {

GlobalBundleAdjustmentResult GlobalBundleAdjustment(Map* map,
                                                    const BundleAdjustmentOptions& options,
                                                    LocalMappingControl* control) {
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
  if (result.solve.aborted) return result;

  const ScopedLocalMappingPause pause(control);
  Map::WriteLock lock = map->LockForWriting();
  std::unordered_map<const KeyFrame*, Pose> solved;
  for (std::size_t k = 0; k < window.keyframes.size(); ++k) {
    if (!window.keyframes[k]->bad) {
      solved[window.keyframes[k]] = window.problem.keyframes[k].T_cam_world;
    }
  }
  std::unordered_map<MapPoint*, Eigen::Vector3d> solved_points;
  for (std::size_t p = 0; p < window.points.size(); ++p) {
    if (!window.points[p]->bad) {
      solved_points[window.points[p].get()] = window.problem.points[p].p_world;
    }
  }
  result.updates = ApplyCorrectedPoses(solved, solved_points, map, lock);
  return result;
}

}  // namespace rgbds::slam

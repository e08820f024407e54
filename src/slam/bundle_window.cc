#include "bundle_window.h"

#include <map>
#include <utility>

namespace rgbds::slam {

BundleWindow MakeBundleWindow(const Map& map, const std::vector<KeyFrame*>& free_keyframes,
                              const std::vector<KeyFrame*>& fixed_keyframes,
                              std::vector<std::shared_ptr<MapPoint>> points) {
  BundleWindow window;
  window.points = std::move(points);
  std::map<const KeyFrame*, int> keyframe_index;
  auto add_keyframe = [&](KeyFrame* keyframe, bool fixed) {
    BundleKeyFrame entry;
    entry.id = keyframe->id;
    entry.T_cam_world = keyframe->T_cam_world;
    entry.fixed = fixed || keyframe == map.FirstKeyFrame();
    keyframe_index[keyframe] = static_cast<int>(window.keyframes.size());
    window.keyframes.push_back(keyframe);
    window.problem.keyframes.push_back(entry);
  };
  for (KeyFrame* keyframe : free_keyframes) add_keyframe(keyframe, false);
  for (KeyFrame* keyframe : fixed_keyframes) add_keyframe(keyframe, true);

  for (std::size_t p = 0; p < window.points.size(); ++p) {
    const MapPoint& point = *window.points[p];
    window.problem.points.push_back({point.id, point.p_world});
    for (const auto& [observer, index] : point.observations) {
      const auto found = keyframe_index.find(observer);
      if (found == keyframe_index.end()) continue;
      const FrameFeatures& features = *observer->features;
      const auto i = static_cast<std::size_t>(index);
      BundleObservation observation;
      observation.keyframe = found->second;
      observation.point = static_cast<int>(p);
      observation.pixel = features.undistorted[i].cast<double>();
      if (features.HasDepth(i)) observation.u_right = features.u_right[i];
      observation.information =
          observer->calibration
              ->inverse_level_sigma2[static_cast<std::size_t>(features.keypoints[i].octave)];
      window.problem.observations.push_back(observation);
    }
  }
  return window;
}

std::vector<KeyFramePoseUpdate> ApplyBundleWindow(const BundleWindow& window, Map* map,
                                                  const Map::WriteLock& lock) {
  std::vector<KeyFramePoseUpdate> updates;
  for (std::size_t k = 0; k < window.keyframes.size(); ++k) {
    KeyFrame* keyframe = window.keyframes[k];
    if (window.problem.keyframes[k].fixed || keyframe->bad) continue;
    keyframe->T_cam_world = window.problem.keyframes[k].T_cam_world;
    updates.push_back({keyframe->id, keyframe->T_world_cam()});
  }
  for (const BundleObservation& observation : window.problem.observations) {
    if (!observation.outlier) continue;
    MapPoint* point = window.points[static_cast<std::size_t>(observation.point)].get();
    KeyFrame* observer = window.keyframes[static_cast<std::size_t>(observation.keyframe)];
    if (!point->bad) map->EraseObservation(point, observer, lock);
  }
  for (std::size_t p = 0; p < window.points.size(); ++p) {
    MapPoint* point = window.points[p].get();
    if (point->bad) continue;
    point->p_world = window.problem.points[p].p_world;
    map->UpdatePointStatistics(point, lock);
  }
  return updates;
}

}  // namespace rgbds::slam

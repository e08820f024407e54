#include "bundle_window.h"

#include <deque>
#include <map>
#include <set>
#include <utility>

namespace rgbds::slam {

// Culled keyframes keep their pose relative to their parent: when a correction moved the good
// ancestor one hangs from, it moved too (those whose pose is followed, Map::FollowPose, have
// Gaussians that must follow).
void AppendCulledFollowers(const Map& map, std::vector<KeyFramePoseUpdate>* updates) {
  if (map.FollowedCulledKeyFrames().empty()) return;
  std::set<std::int64_t> moved;
  for (const KeyFramePoseUpdate& update : *updates) moved.insert(update.keyframe_id);
  for (KeyFrame* culled : map.FollowedCulledKeyFrames()) {
    const KeyFrame* ancestor = culled->parent;
    while (ancestor != nullptr && ancestor->bad) ancestor = ancestor->parent;
    if (ancestor == nullptr || moved.count(ancestor->id) == 0) continue;
    updates->push_back({culled->id, map.KeyFramePose(culled).inverse()});
  }
}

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
      if (features.HasDepth(i)) {
        observation.disparity_information =
            observer->calibration->DisparityInformation(features.depth[i]);
      }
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
  AppendCulledFollowers(*map, &updates);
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

std::vector<KeyFramePoseUpdate> ApplyCorrectedPoses(
    const std::unordered_map<const KeyFrame*, Pose>& solved,
    const std::unordered_map<MapPoint*, Eigen::Vector3d>& solved_points, Map* map,
    const Map::WriteLock& lock) {
  // New poses from the spanning tree's root down.
  std::unordered_map<const KeyFrame*, Pose> new_pose;
  std::deque<KeyFrame*> queue;
  if (map->FirstKeyFrame() != nullptr) queue.push_back(map->FirstKeyFrame());
  while (!queue.empty()) {
    KeyFrame* keyframe = queue.front();
    queue.pop_front();
    const auto found = solved.find(keyframe);
    if (found != solved.end()) {
      new_pose[keyframe] = found->second;
    } else if (keyframe->parent != nullptr && new_pose.count(keyframe->parent) != 0) {
      const Pose T_cam_parent = keyframe->T_cam_world * keyframe->parent->T_world_cam();
      new_pose[keyframe] = Renormalised(T_cam_parent * new_pose.at(keyframe->parent));
    }
    for (KeyFrame* child : keyframe->children) queue.push_back(child);
  }

  // Every point follows its reference keyframe's correction D = T_new^-1 T_old (a world
  // transform); a solved point then takes its solved position. The viewing direction turns with
  // D and the distance range stays (it is measured from the reference camera, which moves with
  // the point): recomputing them from every observer, as after a local BA, would hold the write
  // lock several times longer on a large map, with tracking waiting.
  std::vector<KeyFramePoseUpdate> updates;
  std::unordered_map<const KeyFrame*, Pose> correction;  // D per moved keyframe
  for (KeyFrame* keyframe : map->KeyFrames()) {
    const auto found = new_pose.find(keyframe);
    if (found == new_pose.end() || found->second.matrix() == keyframe->T_cam_world.matrix()) {
      continue;
    }
    correction[keyframe] = found->second.inverse() * keyframe->T_cam_world;
    keyframe->T_cam_world = found->second;
    updates.push_back({keyframe->id, keyframe->T_world_cam()});
  }
  AppendCulledFollowers(*map, &updates);
  // One pass over the points (a large map's points are scattered in memory: each pass costs
  // cache misses while tracking waits for the lock). A culled reference keyframe moves with its
  // good ancestor, so its D is the ancestor's.
  map->ForEachMapPoint([&](MapPoint* point) {
    const KeyFrame* reference = point->reference_keyframe;
    while (reference != nullptr && reference->bad) reference = reference->parent;
    const auto solved_point = solved_points.find(point);
    const auto found = reference != nullptr ? correction.find(reference) : correction.end();
    if (found != correction.end()) {
      point->normal = found->second.rotation() * point->normal;
      if (solved_point == solved_points.end()) point->p_world = found->second * point->p_world;
    }
    if (solved_point != solved_points.end()) point->p_world = solved_point->second;
  });
  static_cast<void>(lock);  // held by the caller for every change above
  return updates;
}

}  // namespace rgbds::slam

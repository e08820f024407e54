#pragma once

#include <memory>
#include <unordered_map>
#include <vector>

#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"

namespace rgbds::slam {

// The keyframes and points of one bundle adjustment, and the plain-data problem built from them
// (problem.keyframes[k] is keyframes[k], problem.points[p] is points[p]).
struct BundleWindow {
  std::vector<KeyFrame*> keyframes;
  std::vector<std::shared_ptr<MapPoint>> points;
  BundleProblem problem;
};

// Builds the problem: `free_keyframes` optimised (except the map's first keyframe, which holds
// the gauge), `fixed_keyframes` held, every observation of `points` by either kind. The caller
// holds the map's read lock.
// Adds to `updates` (the keyframes a correction moved) the followed culled keyframes
// (Map::FollowPose) that hang from one of them: their pose is relative to that ancestor.
void AppendCulledFollowers(const Map& map, std::vector<KeyFramePoseUpdate>* updates);

BundleWindow MakeBundleWindow(const Map& map, const std::vector<KeyFrame*>& free_keyframes,
                              const std::vector<KeyFrame*>& fixed_keyframes,
                              std::vector<std::shared_ptr<MapPoint>> points);

// Writes the solved poses and points back, skipping what was culled meanwhile, and erases the
// observations the solve flagged as outliers. Returns the moved keyframes' new poses.
std::vector<KeyFramePoseUpdate> ApplyBundleWindow(const BundleWindow& window, Map* map,
                                                  const Map::WriteLock& lock);

// Moves the whole map to new keyframe poses (the caller holds the write lock): the keyframes in
// `solved` (T_cam_world) get theirs, every other good keyframe (created after the solve's copy)
// keeps its pose relative to its spanning-tree parent; the points in `solved_points` get their
// new position, every other point keeps its position in its reference keyframe's camera; the
// points' viewing directions turn with their reference keyframe. Returns the keyframes moved
// (and the culled keyframes hanging from them whose pose is followed, Map::FollowPose).
std::vector<KeyFramePoseUpdate> ApplyCorrectedPoses(
    const std::unordered_map<const KeyFrame*, Pose>& solved,
    const std::unordered_map<MapPoint*, Eigen::Vector3d>& solved_points, Map* map,
    const Map::WriteLock& lock);

}  // namespace rgbds::slam

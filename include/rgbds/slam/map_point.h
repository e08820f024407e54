#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace rgbds::slam {

class KeyFrame;

// Orders keyframes by id, so that every walk over a set of keyframes is deterministic.
struct KeyFrameIdLess {
  bool operator()(const KeyFrame* a, const KeyFrame* b) const;
};

// A 3D landmark of the sparse map.
//
// Thread safety: `id` and `first_keyframe_id` are immutable. Every other member is guarded by the
// owning Map's mutex (Map::ReadLock to read, Map::WriteLock to write), except the two atomic
// tracking counters, which the tracker bumps under a read lock. The map point has no mutex of its
// own, so no lock order between objects exists.
class MapPoint {
 public:
  MapPoint(std::int64_t id, const Eigen::Vector3d& p_world, std::int64_t first_keyframe_id);

  const std::int64_t id;
  const std::int64_t first_keyframe_id;

  Eigen::Vector3d p_world;
  // Keyframes observing the point, with the keypoint index in each (ordered by keyframe id, so
  // every walk over them is deterministic).
  std::map<KeyFrame*, int, KeyFrameIdLess> observations;
  int observation_count = 0;  // ORB-SLAM counts an RGB-D observation twice (it constrains depth)
  // The observation's descriptor with the least median distance to the others.
  cv::Mat descriptor;                                // 1 x 32 CV_8U
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // mean viewing direction (unit)
  // Distances at which the point's keypoint scale is valid (ORB's scale invariance range).
  double min_distance = 0.0;
  double max_distance = 0.0;
  KeyFrame* reference_keyframe = nullptr;
  bool bad = false;
  std::shared_ptr<MapPoint> replaced_by;  // set when fused into another point

  // How often the point was predicted in a tracked frame's view and how often it was matched
  // there; their ratio culls unreliable points.
  std::atomic<int> visible{1};
  std::atomic<int> found{1};
  double FoundRatio() const { return static_cast<double>(found) / visible; }

  // Scratch marks, each written and read by one thread only (the tracker's local map, the local
  // mapper's window), so they need no lock.
  std::int64_t track_reference_for_frame = -1;
  std::int64_t last_frame_seen = -1;
  std::int64_t local_ba_for_keyframe = -1;
  std::int64_t fuse_candidate_for_keyframe = -1;

  // Predicted pyramid level of the point's keypoint at `distance` (ORB-SLAM's PredictScale).
  int PredictLevel(double distance, double log_scale_factor, int levels) const;
};

}  // namespace rgbds::slam

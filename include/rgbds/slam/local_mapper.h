#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"

namespace rgbds::slam {

struct LocalMapperOptions {
  int triangulation_neighbours = 10;  // covisible keyframes searched for new points
  int fuse_neighbours = 10;           // covisible keyframes fused with (plus 5 of each one's)
  int fuse_second_neighbours = 5;
  double fuse_radius = 3.0;  // window radius factor (times the level's scale)
  bool bundle_adjustment = true;
  // Keyframes optimised around the new one (its covisible keyframes by weight); 0 = all of them.
  int max_window_keyframes = 0;
  BundleAdjustmentOptions bundle;
  // A recent point is culled when it was matched in fewer than this fraction of the frames that
  // predicted it in view, or when it has at most `min_observations` observations two keyframes
  // after its creation.
  double min_found_ratio = 0.25;
  int min_observations = 3;
  // A keyframe is redundant when this fraction of its close points is seen by at least
  // `redundant_observers` other keyframes at the same or a finer scale.
  double redundant_ratio = 0.9;
  int redundant_observers = 3;
  // Test hook (0 = off), the local mapper's half of TrackerOptions::odometry_horizon_keyframes:
  // triangulation, fusion and local BA (free and fixed keyframes) only involve the keyframes
  // among the newest this many.
  int horizon_keyframes = 0;

  void Check() const;
};

struct LocalMappingStats {
  std::size_t keyframes = 0;
  std::size_t triangulated_points = 0;
  std::size_t fused_points = 0;
  std::size_t culled_points = 0;
  std::size_t culled_keyframes = 0;
  std::size_t bundle_adjustments = 0;
  std::size_t aborted_bundle_adjustments = 0;
  double milliseconds = 0.0;
};

// A keyframe's new pose after a correction (local BA here; loop closing later), for
// GaussianMapping, whose Gaussians anchored to the keyframe follow it.
struct KeyFramePoseUpdate {
  std::int64_t keyframe_id = -1;
  Pose T_world_cam = Pose::Identity();
};

// Lets loop closing hold local mapping between two keyframes while it corrects the map
// (ORB-SLAM's RequestStop / Release). Pause() returns once the mapper is idle and keeps it so
// until the matching Resume(); pauses may nest.
class LocalMappingControl {
 public:
  virtual ~LocalMappingControl() = default;
  virtual void Pause() = 0;
  virtual void Resume() = 0;
};

// Pauses `control` (may be null: nothing to pause) for the scope.
class ScopedLocalMappingPause {
 public:
  explicit ScopedLocalMappingPause(LocalMappingControl* control) : control_(control) {
    if (control_ != nullptr) control_->Pause();
  }
  ~ScopedLocalMappingPause() {
    if (control_ != nullptr) control_->Resume();
  }
  ScopedLocalMappingPause(const ScopedLocalMappingPause&) = delete;
  ScopedLocalMappingPause& operator=(const ScopedLocalMappingPause&) = delete;

 private:
  LocalMappingControl* control_;
};

// ORB-SLAM's LocalMapping, thread-agnostic: ProcessKeyFrame() runs every step for one keyframe
// that the tracker has already added to the map. It takes the map's locks itself (read locks for
// the searches and to copy the BA window out, short write locks to apply changes).
class LocalMapper {
 public:
  using PoseUpdateCallback = std::function<void(const std::vector<KeyFramePoseUpdate>&)>;

  LocalMapper(const LocalMapperOptions& options, Map* map);

  // `more_keyframes_waiting` (may be empty) lets a threaded caller skip the optional steps
  // (fusion, BA, culling) when the tracker is ahead, as ORB-SLAM does; `abort_bundle` stops a
  // running BA early.
  void ProcessKeyFrame(KeyFrame* keyframe, const std::function<bool()>& more_keyframes_waiting = {},
                       const std::atomic<bool>* abort_bundle = nullptr);

  // Called (from the thread running ProcessKeyFrame, no lock held) with the keyframes that
  // local BA moved.
  void SetPoseUpdateCallback(PoseUpdateCallback callback) { on_pose_update_ = std::move(callback); }

  const LocalMappingStats& stats() const { return stats_; }

 private:
  void CullRecentPoints(KeyFrame* keyframe);
  void TriangulateWithNeighbours(KeyFrame* keyframe);
  void FuseWithNeighbours(KeyFrame* keyframe);
  void RunBundleAdjustment(KeyFrame* keyframe, const std::atomic<bool>* abort_bundle);
  void CullRedundantKeyFrames(KeyFrame* keyframe);
  bool BeyondHorizon(const KeyFrame* other, const KeyFrame* keyframe) const;

  LocalMapperOptions options_;
  Map* map_;
  std::vector<std::shared_ptr<MapPoint>> recent_points_;
  PoseUpdateCallback on_pose_update_;
  LocalMappingStats stats_;
};

}  // namespace rgbds::slam

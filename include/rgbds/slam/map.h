#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/slam/keyframe.h"
#include "rgbds/slam/keyframe_database.h"
#include "rgbds/slam/map_point.h"

namespace rgbds::slam {

// The map database: owns the keyframes and map points, issues their ids, and keeps the
// covisibility graph and the spanning tree consistent.
//
// Locking: one reader-writer mutex guards the whole graph (every mutable member of KeyFrame and
// MapPoint). Take ReadLock() to read (the tracker while it matches, the local mapper while it
// searches), WriteLock() to change anything, for short sections only (long computations such as
// bundle adjustment copy their input out under a read lock, solve unlocked and write back).
// Members that change the graph take the caller's WriteLock as proof that it is held; no other
// class has a mutex on map data, so there is no lock order to get wrong.
//
// Lifetime: keyframes stay allocated until the map is destroyed, also when culled (flagged bad),
// so the raw KeyFrame pointers of observations and of the tracker's trajectory stay valid. A
// culled keyframe releases its keypoints, bag of words and map point slots and keeps its ids,
// timestamp and pose link to its parent: a long run creates keyframes at a steady rate and culls
// most of them, and each used to keep ~200 KB of matching data. Map points are shared: a point
// erased from the map lives on while a frame still refers to it.
class Map {
 public:
  using ReadLock = std::shared_lock<std::shared_mutex>;
  using WriteLock = std::unique_lock<std::shared_mutex>;

  Map() = default;
  Map(const Map&) = delete;
  Map& operator=(const Map&) = delete;

  ReadLock LockForReading() const { return ReadLock(mutex_); }
  WriteLock LockForWriting() { return WriteLock(mutex_); }

  std::int64_t NextKeyFrameId() { return next_keyframe_id_++; }

  // --- Changes (the caller holds the write lock) ---

  // Adds a keyframe (its map_points entries are registered as observations) and returns it.
  KeyFrame* AddKeyFrame(std::shared_ptr<KeyFrame> keyframe, const WriteLock& lock);
  // A new point observed by `keyframe` at keypoint `index` (the observation is added).
  std::shared_ptr<MapPoint> CreateMapPoint(const Eigen::Vector3d& p_world, KeyFrame* keyframe,
                                           int index, const WriteLock& lock);
  void AddObservation(const std::shared_ptr<MapPoint>& point, KeyFrame* keyframe, int index,
                      const WriteLock& lock);
  // Removes the observation; a point left with fewer than 2 observations becomes bad.
  void EraseObservation(MapPoint* point, KeyFrame* keyframe, const WriteLock& lock);
  // Flags the point bad, removes it from every keyframe observing it and from the map.
  void SetBad(MapPoint* point, const WriteLock& lock);
  // Moves every observation of `old_point` to `new_point` (where the keyframe does not already
  // observe it) and flags the old point bad with replaced_by = new_point.
  void Replace(MapPoint* old_point, const std::shared_ptr<MapPoint>& new_point,
               const WriteLock& lock);
  // Recomputes the point's representative descriptor, normal and scale-invariance range.
  void UpdatePointStatistics(MapPoint* point, const WriteLock& lock);
  // Only the normal and the range (after a point or its observers moved; the descriptor depends
  // on the observations alone).
  void UpdatePointGeometry(MapPoint* point, const WriteLock& lock);
  // Recomputes the keyframe's covisibility edges from its points (both directions) and, the first
  // time, attaches it to the spanning tree under its strongest neighbour.
  void UpdateConnections(KeyFrame* keyframe, const WriteLock& lock);
  // Culls a keyframe: drops its observations and edges, removes it from the keyframe database
  // and reattaches its children to the spanning tree (each to its most covisible candidate
  // parent), then releases its matching data (KeyFrame::ReleaseMatchingData). The first keyframe
  // and keyframes with loop edges are never culled.
  void SetBad(KeyFrame* keyframe, const WriteLock& lock);
  // Removes every keyframe and point, flagging them bad and disconnected (the objects stay alive
  // while referenced elsewhere, so a thread still holding one adds nothing to the new map).
  void Clear(const WriteLock& lock);

  // --- Restoring a saved map (map_database.h; the caller holds the write lock) ---

  // Takes in a keyframe as it was saved. A good one becomes a keyframe of the map and enters the
  // keyframe database (when it has a bag of words); a culled one (bad, with its parent and
  // T_cam_parent) is kept for the poses of what refers to it. Unlike AddKeyFrame it registers no
  // observation and changes no link: the caller restores map_points, observations, covisibility
  // and the tree as saved. Throws rgbds::Error for an id already in the map (keyframes that
  // Clear() left without a parent do not count).
  void RestoreKeyFrame(std::shared_ptr<KeyFrame> keyframe, const WriteLock& lock);
  // Takes in a good map point as saved (observations and statistics already set). Throws
  // rgbds::Error for a bad point or an id already in the map.
  void RestoreMapPoint(std::shared_ptr<MapPoint> point, const WriteLock& lock);
  // Sets the spanning tree's root and the id counters. The counters only go up, so that no id
  // this map issued before is issued again.
  void RestoreRootAndIds(KeyFrame* first_keyframe, std::int64_t next_keyframe_id,
                         std::int64_t next_point_id, const WriteLock& lock);

  // --- Reads (the caller holds a read or the write lock) ---

  // The ids the map issues next (NextKeyFrameId(), CreateMapPoint()), for saving it.
  std::int64_t KeyFrameIdCounter() const { return next_keyframe_id_; }
  std::int64_t MapPointIdCounter() const { return next_point_id_; }

  std::vector<KeyFrame*> KeyFrames() const;                  // good keyframes by id
  std::vector<std::shared_ptr<MapPoint>> MapPoints() const;  // good points by id
  // Calls visit(point) for every good point in id order, without copying the list (the caller
  // holds the write lock when visit changes them).
  template <typename Visit>
  void ForEachMapPoint(Visit visit) const {
    for (const auto& [id, point] : points_) visit(point.get());
  }
  std::size_t KeyFrameCount() const { return keyframes_.size(); }
  std::size_t MapPointCount() const { return points_.size(); }
  KeyFrame* FirstKeyFrame() const { return first_keyframe_; }
  // Keyframes culled from this map (their poses follow their spanning-tree parents), by id.
  std::vector<KeyFrame*> CulledKeyFrames() const;
  // Marks a keyframe whose pose a consumer follows (GaussianMapping anchors Gaussians to it):
  // corrections keep reporting its pose after it is culled. Reporting every culled keyframe
  // instead cost each bundle adjustment a pass over all of them, tens of thousands on a long run.
  void FollowPose(KeyFrame* keyframe, const WriteLock& lock);
  // The culled keyframes marked by FollowPose, in the order they were culled or marked.
  const std::vector<KeyFrame*>& FollowedCulledKeyFrames() const { return followed_culled_; }
  // Place recognition over the good keyframes that have a bag of words.
  const KeyFrameDatabase& database() const { return database_; }
  // T_cam_world of a keyframe, following the spanning tree up from a culled one.
  Pose KeyFramePose(const KeyFrame* keyframe) const;
  // Incremented by every change (a cheap "has anything moved" check for observers).
  std::uint64_t version() const { return version_; }

 private:
  void CheckLock(const WriteLock& lock) const;

  mutable std::shared_mutex mutex_;
  std::atomic<std::int64_t> next_keyframe_id_{0};
  std::int64_t next_point_id_ = 0;
  std::map<std::int64_t, std::shared_ptr<KeyFrame>> keyframes_;  // good ones
  std::vector<std::shared_ptr<KeyFrame>> culled_keyframes_;      // kept alive for pointers
  std::vector<KeyFrame*> followed_culled_;                       // culled, pose_followed
  std::map<std::int64_t, std::shared_ptr<MapPoint>> points_;
  KeyFrame* first_keyframe_ = nullptr;
  KeyFrameDatabase database_;
  std::uint64_t version_ = 0;
};

}  // namespace rgbds::slam

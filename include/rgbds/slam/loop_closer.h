#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <utility>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/local_bundle_adjustment.h"
#include "rgbds/slam/optim/pose_graph_optimization.h"
#include "rgbds/slam/optim/rigid_registration.h"

namespace rgbds::slam {

struct LoopClosingOptions {
  // No loop is searched before the map has this many keyframes, nor within this many keyframes
  // after the last closed loop.
  int min_map_keyframes = 12;
  int keyframes_between_loops = 10;
  // A candidate is accepted once its covisibility group was consistent with the candidates of
  // this many consecutive keyframes (ORB-SLAM: 3).
  int consistency_threshold = 3;
  // ORB-SLAM3's faster path: the best `immediate_candidates` of each query are verified at once
  // and accepted when the query's `immediate_confirmations` best covisible keyframes, moved by
  // the same correction, each match the loop side's local map as well (min_loop_matches).
  int immediate_candidates = 3;
  int immediate_confirmations = 2;
  // Geometric verification (RGB-D: a rigid transform, no scale).
  float bow_ratio = 0.75f;
  int min_bow_matches = 20;   // descriptor matches within vocabulary nodes
  RigidRansacOptions ransac;  // 3D-3D RANSAC (its min_inliers: 20)
  int min_pose_inliers = 20;  // after refining the pose on the matched points
  int min_loop_matches = 40;  // after projecting the loop side's local map
  // Essential graph: covisibility edges with at least this weight (plus the spanning tree and
  // the loop edges).
  int essential_min_weight = 100;
  PoseGraphOptions pose_graph;
  // Global bundle adjustment after each loop: in a background thread that a new loop aborts, or
  // (background = false: sequential, deterministic runs) before ProcessKeyFrame returns.
  bool global_bundle_adjustment = true;
  bool background_global_bundle_adjustment = true;
  BundleAdjustmentOptions global_bundle;

  void Check() const;  // throws rgbds::Error naming the field out of range
};

using SteadyTime = std::chrono::steady_clock::time_point;

// Nice steps of the global-BA thread: its half-second solves yield the CPU to tracking (and local
// mapping) on a machine with few cores.
constexpr int kBackgroundNice = 10;

// One closed loop, for logs and the run's statistics.
struct LoopClosure {
  std::int64_t query_keyframe = -1;
  std::int64_t loop_keyframe = -1;
  int matches = 0;  // matched map points between the two sides after verification
  // The correction of the query keyframe: translation (m) and rotation (degrees).
  double correction_metres = 0.0;
  double correction_degrees = 0.0;
  int essential_graph_keyframes = 0;
  int essential_graph_edges = 0;
  SteadyTime correction_start;  // from pausing local mapping to the corrected map
  SteadyTime correction_end;
  double essential_graph_ms = 0.0;
  double write_locked_ms = 0.0;  // time the correction held the map's write lock
  // Global BA: whether it ran to the end and was applied, and when.
  bool global_bundle_applied = false;
  bool global_bundle_aborted = false;
  SteadyTime global_bundle_start;
  SteadyTime global_bundle_end;
};

struct LoopClosingStats {
  std::size_t keyframes = 0;   // processed
  std::size_t queries = 0;     // database queries made
  std::size_t candidates = 0;  // database candidates returned
  std::size_t consistent_candidates = 0;
  std::size_t rejected_geometry = 0;  // consistent candidates that failed verification
  double query_ms = 0.0;              // summed database query time
  double verification_ms = 0.0;
  std::vector<LoopClosure> loops;
};

// ORB-SLAM's LoopClosing for RGB-D, thread-agnostic: ProcessKeyFrame() runs detection and, on a
// verified loop, the correction for one keyframe that local mapping has finished. Detection:
// database candidates scoring at least the keyframe's worst covisible neighbour, kept when
// their covisibility groups stay consistent over consecutive keyframes. Verification: bag-of-
// words matches, 3D-3D RANSAC, pose refinement on the matched points, more matches from the
// loop side's local map. Correction: the query keyframe and its neighbours moved by the loop's
// transform with their points, duplicated points fused, then essential-graph optimisation and
// the points moved with their reference keyframes, then global BA.
//
// Locking: the map's locks are taken for short sections only (queries and copies under a read
// lock, the changes under the write lock); the pose graph and the global BA are solved without a
// lock, so tracking never waits for them. Every correction is reported to the pose-update
// callback (GaussianMapping's keyframes follow).
class LoopCloser {
 public:
  // `control` (may be null) pauses local mapping during corrections.
  LoopCloser(const LoopClosingOptions& options, Map* map, LocalMappingControl* control);
  // Aborts and joins a background global BA.
  ~LoopCloser();
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  // Returns true when a loop was closed at this keyframe.
  bool ProcessKeyFrame(KeyFrame* keyframe);
  // Waits until a background global BA has finished (and been applied). Rethrows its error.
  void WaitForGlobalBundleAdjustment();
  bool GlobalBundleAdjustmentRunning() const;

  // Called with the keyframes each correction moved (loop, essential graph, global BA), from the
  // thread that made it, with no lock held.
  void SetPoseUpdateCallback(LocalMapper::PoseUpdateCallback callback);

  LoopClosingStats stats() const;

 private:
  struct Verified {
    KeyFrame* loop = nullptr;
    Pose T_cam_world;                                // the query keyframe's corrected pose
    std::vector<std::shared_ptr<MapPoint>> matches;  // per query keypoint: the loop side's point
    std::vector<std::shared_ptr<MapPoint>> loop_points;  // the loop side's local map
    int match_count = 0;
  };

  struct Candidate {
    KeyFrame* keyframe = nullptr;
    bool consistent = false;  // through temporal consistency (else: an immediate candidate)
  };

  std::vector<Candidate> DetectCandidates(KeyFrame* keyframe);
  bool Verify(KeyFrame* keyframe, const std::vector<Candidate>& candidates, Verified* verified);
  void Correct(KeyFrame* keyframe, const Verified& verified);
  void StartGlobalBundleAdjustment(std::size_t loop_index);
  void RunGlobalBundleAdjustment(std::size_t loop_index);
  void StopGlobalBundleAdjustment();
  void Report(const std::vector<KeyFramePoseUpdate>& updates);

  LoopClosingOptions options_;
  Map* map_;
  LocalMappingControl* control_;
  LocalMapper::PoseUpdateCallback on_pose_update_;

  // Consistency state: the covisibility groups of the last keyframe's candidates with their
  // consecutive-consistency counts.
  std::vector<std::pair<std::set<KeyFrame*, KeyFrameIdLess>, int>> consistent_groups_;
  std::int64_t last_loop_keyframe_id_ = -1000000;

  mutable std::mutex stats_mutex_;
  LoopClosingStats stats_;

  std::thread global_bundle_thread_;
  std::atomic<bool> abort_global_bundle_{false};
  std::atomic<bool> global_bundle_running_{false};
  std::exception_ptr global_bundle_error_;  // guarded by stats_mutex_
};

}  // namespace rgbds::slam

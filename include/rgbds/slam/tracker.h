#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/core/settings.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/slam/dense_depth_sampler.h"
#include "rgbds/slam/frame.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/optim/pose_optimization.h"

namespace rgbds::slam {

// Where the tracker hands new keyframes (LocalMapping, or an inline mapper in sequential mode).
class KeyFrameSink {
 public:
  virtual ~KeyFrameSink() = default;
  // Whether the mapper is idle and wants keyframes.
  virtual bool AcceptsKeyFrames() const = 0;
  virtual std::size_t QueuedKeyFrames() const = 0;
  // Asks a running local bundle adjustment to stop early (a keyframe is coming).
  virtual void InterruptBundleAdjustment() = 0;
  // The keyframe is already in the map (with its new points and covisibility edges).
  virtual void InsertKeyFrame(KeyFrame* keyframe) = 0;
  // Keyframes the tracker itself moved (only the drift test hook does), reported after the map
  // lock is released, like the local mapper's and the loop closer's corrections.
  virtual void KeyFramesMoved(const std::vector<KeyFramePoseUpdate>& /*updates*/) {}
};

enum class TrackingState { kNotInitialised, kOk, kLost };
const char* TrackingStateName(TrackingState state);

struct TrackerOptions {
  features::OrbExtractorOptions orb;  // ORBextractor.*
  double th_depth_baselines = 40.0;   // Stereo.ThDepth
  double baseline = 0.08;             // Stereo.b (metres)
  // Keypoints with depth needed to start a map (ORB-SLAM: 500; FromSettings: at most half of
  // ORBextractor.nFeatures).
  int min_initial_points = 500;
  // Pose-optimisation inliers for a frame to count as tracked (more right after relocalising).
  int min_inliers = 30;
  int min_inliers_after_relocalisation = 50;
  // Keyframe decision: one at least every max_frames_between_keyframes frames (Camera.fps).
  int max_frames_between_keyframes = 30;
  // Dense-map coverage (Gaussian.keyframeTranslation / Gaussian.keyframeRotation): a tracked
  // frame this far (metres / degrees) from the last keyframe becomes one even while tracking is
  // strong, so that GaussianMapping gets a view of everything the camera sweeps past (ORB-SLAM's
  // rule alone lets a fast sweep over a well-tracked scene go 40 frames and 36 degrees without a
  // keyframe, and the map has a hole there). 0 = off.
  double coverage_translation = 0.0;
  double coverage_rotation_deg = 0.0;
  // Fewer tracked close points than this (with enough untracked close ones) asks for a keyframe.
  int min_tracked_close_points = 100;
  // Each new keyframe gets map points for its closest untracked keypoints with depth: all those
  // under the depth threshold, and at least this many.
  int new_close_points = 100;
  // Keyframes keep their RGB, depth and semantic images (GaussianMapping needs them).
  bool keep_keyframe_images = false;
  // A lost tracker with at most this many keyframes in the map starts a new map.
  int reset_when_lost_with_keyframes = 5;
  // A dropout (black or depthless frames, a covered lens) of at most this many frames is
  // bridged by the motion model before relocalising: the pose it extrapolates over the lost
  // frames seeds a projection search, which on repeated texture (stripes, tiles) finds the true
  // pose where relocalisation, with no prior, can settle on one shifted by the pattern's period.
  // 0: always relocalise.
  int max_dropout_frames = 10;
  PoseOptimizationOptions pose_optimization;
  // The dense depth term of the local-map pose optimisation (Tracking.dense*): the frame's depth
  // against the last keyframe's, point-to-plane.
  DenseDepthOptions dense;
  // Tracking.depthWeights: keypoint depths weighted by the depth noise model (dense.noise) in
  // pose optimisation and bundle adjustment (FrameCalibration::depth_weights).
  bool depth_weights = true;
  // Test hook (0 = off): the local map is limited to the newest this many keyframes and the
  // points they created, as if the scene were too large for older parts to come back into view.
  // Tracking then drifts like visual odometry until a loop is closed (the loop-closing tests and
  // figures use it to give loop closure real drift to correct).
  int odometry_horizon_keyframes = 0;
  // Test hook (0 = off; needs the horizon): a deliberate heading drift. At each new keyframe
  // the recent part of the map (the keyframes of the last 2 x horizon and the points they
  // created, with the current frame) turns by this many degrees about the vertical axis through
  // the current camera. The turn is rigid and reaches back beyond what tracking and local BA
  // look at, so nothing local can see or undo it, as with odometry drift in a large scene; only
  // a loop closure can.
  double drift_degrees_per_keyframe = 0.0;

  static TrackerOptions FromSettings(const Settings& settings);
  void Check() const;
};

struct FrameTrackingStats {
  std::chrono::steady_clock::time_point started;  // when Track() began on this frame
  std::size_t frame_index = 0;
  double timestamp = 0.0;
  TrackingState state = TrackingState::kNotInitialised;
  int features = 0;
  int features_with_depth = 0;
  int matches = 0;       // pose-optimisation inliers that are map points
  int dense_points = 0;  // points of the dense depth term in the final pose (0: not used)
  bool keyframe = false;
  bool relocalised = false;  // tracked again after being lost
  bool bridged = false;      // ... by the motion model over a short dropout, not by relocalising
  bool new_map = false;      // the map was (re)started on this frame
  double extraction_ms = 0.0;
  double tracking_ms = 0.0;  // everything after the extraction, except inline_mapping_ms
  // Time the keyframe sink took on this thread (sequential mode runs local mapping there; a
  // threaded sink only queues).
  double inline_mapping_ms = 0.0;
};

// ORB-SLAM's RGB-D tracking, thread-agnostic: Track() processes one frame and returns its
// statistics. Frame poses are kept relative to their reference keyframe, so Trajectory() follows
// every later correction of the keyframes.
class Tracker {
 public:
  // `vocabulary` (may be null; must outlive the tracker): keyframes get bags of words for place
  // recognition, and relocalisation searches the keyframe database. Without one, relocalisation
  // ranks keyframes by thumbnail correlation. A `map` that already holds keyframes (a loaded map
  // database) is continued: the tracker starts lost and relocalises in it, and never replaces it
  // with a new map.
  Tracker(const TrackerOptions& options, const PinholeCamera& camera, Map* map, KeyFrameSink* sink,
          const features::Vocabulary* vocabulary = nullptr);

  FrameTrackingStats Track(const FrameData& frame);

  TrackingState state() const { return state_; }
  // T_world_cam of every tracked frame (lost ones are left out), from the current keyframe poses.
  // Takes the map's read lock.
  Trajectory EstimatedTrajectory() const;
  const std::shared_ptr<const FrameCalibration>& calibration() const { return calibration_; }

 private:
  struct TrajectoryRecord {
    double timestamp = 0.0;
    KeyFrame* reference = nullptr;  // null: not tracked
    Pose T_cam_reference = Pose::Identity();
  };

  bool Initialise(const FrameData& data, FrameTrackingStats* stats);
  // The last frame's pose from its reference keyframe's current pose (under the read lock).
  void RefreshLastFramePose();
  // Temporary points from the last frame's close keypoints without a map point.
  void UpdateLastFrame();
  void ReplaceFusedPointsInLastFrame();
  // Descriptor matches against the reference keyframe, pose from RANSAC PnP (else, unless the
  // motion prediction just failed, from the last pose) and optimisation.
  bool TrackReferenceKeyFrame(bool prediction_failed);
  bool TrackWithMotionModel();
  // After a short dropout: the motion model over the lost frames (see max_dropout_frames).
  bool TrackThroughDropout();
  // Both of the above: projection matching of the last frame's points in a window of `radius`
  // pixels around the predicted pose, then the pose optimised (20 matches, 10 inliers needed).
  bool TrackFromPrediction(const Pose& predicted, double radius);
  bool TrackLocalMap(int* inliers);
  bool Relocalise();
  // EPnP RANSAC over the current matches: on success sets the pose and keeps only the inlier
  // matches; false (nothing changed) with fewer than `min_inliers` inliers.
  bool PoseFromPnpRansac(int min_inliers);
  void UpdateLocalMap();
  // `with_dense`: with the dense depth term against the last keyframe, when there is one.
  int OptimizeCurrentPose(bool with_dense = false);
  // The current frame's dense level becomes the reference of the dense depth term.
  void UseAsDenseReference(KeyFrame* keyframe);
  // OptimizeCurrentPose(), then drops the outlier matches; returns the remaining matches to map
  // points (temporary motion-model points not counted).
  int OptimizeAndKeepInliers();
  bool NeedNewKeyFrame(int inliers) const;
  // Whether the current frame is coverage_translation / coverage_rotation_deg from the last
  // keyframe (with the map's read lock held).
  bool MovedFarFromLastKeyFrame() const;
  // Makes the current frame a keyframe; `record` (the frame's pose relative to its reference)
  // is re-based on the new keyframe.
  void CreateNewKeyFrame(const FrameData& data, TrajectoryRecord* record);
  // The drift test hook (see TrackerOptions::drift_degrees_per_keyframe).
  // Returns the keyframes it moved (with their followed culled ones), `newest` left out: it is
  // not handed to the sink yet.
  std::vector<KeyFramePoseUpdate> InjectDrift(KeyFrame* newest, const Map::WriteLock& lock);
  KeyFrameImages ImagesOf(const FrameData& data) const;
  // The current frame's bag of words (computed once per frame), null without a vocabulary.
  std::shared_ptr<const features::BagOfWords> CurrentBagOfWords();
  // Keyframes to try for relocalisation, best first.
  std::vector<KeyFrame*> RelocalisationCandidates();
  void StartNewMap();
  // Passes a keyframe to the sink, timing the call (sink_ms_).
  void HandToSink(KeyFrame* keyframe);

  TrackerOptions options_;
  std::shared_ptr<const FrameCalibration> calibration_;
  features::OrbExtractor extractor_;
  Map* map_;
  KeyFrameSink* sink_;
  const features::Vocabulary* vocabulary_;
  std::shared_ptr<const features::BagOfWords> current_bow_;

  TrackingState state_ = TrackingState::kNotInitialised;
  std::int64_t next_frame_id_ = 0;
  Frame current_;
  Frame last_;
  std::optional<Pose> velocity_;          // T_current_last of the last tracked step
  std::optional<Pose> velocity_at_loss_;  // velocity_ when tracking was lost
  int frames_lost_ = 0;                   // frames since the last tracked one
  KeyFrame* reference_keyframe_ = nullptr;
  KeyFrame* last_keyframe_ = nullptr;
  std::int64_t last_keyframe_frame_id_ = 0;
  std::int64_t last_relocalisation_frame_id_ = -1000;
  std::vector<KeyFrame*> local_keyframes_;
  std::vector<std::shared_ptr<MapPoint>> local_points_;
  std::vector<TrajectoryRecord> trajectory_;
  double sink_ms_ = 0.0;
  bool continues_map_ = false;
  // The dense depth term (null sampler: off): the current frame's level and the reference.
  std::unique_ptr<DenseDepthSampler> dense_sampler_;
  DenseDepthLevel current_dense_;
  KeyFrame* dense_reference_keyframe_ = nullptr;
  DenseDepthLevel dense_reference_;
  int dense_points_ = 0;  // of the last optimisation with the term
};

}  // namespace rgbds::slam

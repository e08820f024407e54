#include "rgbds/slam/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "bundle_window.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"
#include "rgbds/slam/orb_matcher.h"

namespace rgbds::slam {
namespace {

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Keypoints with depth, nearest first.
std::vector<std::size_t> IndicesByDepth(const FrameFeatures& features) {
  std::vector<std::size_t> indices;
  for (std::size_t i = 0; i < features.size(); ++i) {
    if (features.HasDepth(i)) indices.push_back(i);
  }
  std::sort(indices.begin(), indices.end(), [&](std::size_t a, std::size_t b) {
    return features.depth[a] != features.depth[b] ? features.depth[a] < features.depth[b] : a < b;
  });
  return indices;
}

}  // namespace

const char* TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kNotInitialised:
      return "not-initialised";
    case TrackingState::kOk:
      return "ok";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

TrackerOptions TrackerOptions::FromSettings(const Settings& settings) {
  TrackerOptions options;
  options.orb = features::OrbExtractorOptions::FromSettings(settings.orb);
  options.th_depth_baselines = settings.rgbd.th_depth;
  options.baseline = settings.rgbd.baseline;
  // ORB-SLAM's 500 of its 1000 features: half the extractor's budget, so that a small budget
  // (small images: `synth --width 160` asks for 200) can still start a map.
  options.min_initial_points = std::min(options.min_initial_points, settings.orb.n_features / 2);
  options.max_frames_between_keyframes =
      std::max(1, static_cast<int>(std::lround(settings.camera.fps)));
  options.coverage_translation = settings.gaussian.keyframe_translation;
  options.coverage_rotation_deg = settings.gaussian.keyframe_rotation;
  options.dense.enabled = settings.tracking.dense_depth;
  options.dense.level = settings.tracking.dense_level;
  options.dense.weight = settings.tracking.dense_weight;
  options.depth_weights = settings.tracking.depth_weights;
  options.pose_optimization.adaptive_depth_noise = settings.tracking.adaptive_depth_noise;
  options.dense.noise.constant *= settings.tracking.depth_noise_scale;
  options.dense.noise.quadratic *= settings.tracking.depth_noise_scale;
  return options;
}

void TrackerOptions::Check() const {
  orb.Check();
  RGBDS_CHECK(th_depth_baselines > 0.0, "Stereo.ThDepth is {}, expected > 0", th_depth_baselines);
  RGBDS_CHECK(baseline > 0.0, "Stereo.b is {}, expected a positive baseline in metres", baseline);
  RGBDS_CHECK(min_initial_points > 0, "tracker min_initial_points is {}, expected > 0",
              min_initial_points);
  RGBDS_CHECK(min_inliers > 0 && min_inliers_after_relocalisation > 0,
              "tracker inlier thresholds are {} and {}, expected > 0", min_inliers,
              min_inliers_after_relocalisation);
  RGBDS_CHECK(max_dropout_frames >= 0, "tracker max_dropout_frames is {}, expected >= 0",
              max_dropout_frames);
  RGBDS_CHECK(coverage_translation >= 0.0 && coverage_rotation_deg >= 0.0,
              "tracker coverage thresholds are {} m and {} degrees, expected >= 0 (0 = off)",
              coverage_translation, coverage_rotation_deg);
  RGBDS_CHECK(max_frames_between_keyframes > 0,
              "tracker max_frames_between_keyframes is {}, expected > 0",
              max_frames_between_keyframes);
  RGBDS_CHECK(drift_degrees_per_keyframe == 0.0 || odometry_horizon_keyframes > 0,
              "tracker drift_degrees_per_keyframe {} needs odometry_horizon_keyframes > 0",
              drift_degrees_per_keyframe);
  RGBDS_CHECK(odometry_horizon_keyframes >= 0,
              "tracker odometry_horizon_keyframes is {}, expected >= 0",
              odometry_horizon_keyframes);
  pose_optimization.Check();
  if (dense.enabled) dense.Check();
}

Tracker::Tracker(const TrackerOptions& options, const PinholeCamera& camera, Map* map,
                 KeyFrameSink* sink, const features::Vocabulary* vocabulary)
    : options_(options),
      extractor_(options.orb),
      map_(map),
      sink_(sink),
      vocabulary_(vocabulary != nullptr && !vocabulary->empty() ? vocabulary : nullptr) {
  options_.Check();
  camera.Check("tracker camera");
  calibration_ = FrameCalibration::Make(camera, options_.baseline, options_.th_depth_baselines,
                                        extractor_, options_.depth_weights, options_.dense.noise);
  if (options_.dense.enabled) {
    dense_sampler_ =
        std::make_unique<DenseDepthSampler>(camera, options_.dense.level, options_.dense.noise);
  }
  // A map to continue (a loaded map database): the first frames relocalise in it, and it is
  // never discarded for a new one.
  const Map::ReadLock lock = map_->LockForReading();
  const std::vector<KeyFrame*> keyframes = map_->KeyFrames();
  if (!keyframes.empty()) {
    state_ = TrackingState::kLost;
    continues_map_ = true;
    for (const KeyFrame* keyframe : keyframes) {
      next_frame_id_ = std::max(next_frame_id_, keyframe->frame_id + 1);
    }
    last_keyframe_frame_id_ = next_frame_id_;
  }
}

FrameTrackingStats Tracker::Track(const FrameData& data) {
  const auto start = std::chrono::steady_clock::now();
  FrameTrackingStats stats;
  stats.started = start;
  stats.frame_index = data.index;
  stats.timestamp = data.timestamp;

  current_ = Frame();
  current_.id = next_frame_id_++;
  current_.frame_index = data.index;
  current_.timestamp = data.timestamp;
  current_.calibration = calibration_;
  current_.features = ExtractFrameFeatures(*calibration_, &extractor_, data.rgb, data.depth);
  current_.map_points.assign(current_.size(), nullptr);
  current_.outlier.assign(current_.size(), false);
  current_bow_.reset();
  stats.extraction_ms = MillisecondsSince(start);
  stats.features = static_cast<int>(current_.size());
  for (std::size_t i = 0; i < current_.size(); ++i) {
    stats.features_with_depth += current_.features->HasDepth(i) ? 1 : 0;
  }
  const auto tracking_start = std::chrono::steady_clock::now();
  sink_ms_ = 0.0;
  dense_points_ = 0;
  if (dense_sampler_ != nullptr) current_dense_ = dense_sampler_->Sample(data.depth);

  if (state_ == TrackingState::kNotInitialised) {
    Initialise(data, &stats);
    stats.state = state_;
    stats.inline_mapping_ms = sink_ms_;
    stats.tracking_ms = MillisecondsSince(tracking_start) - sink_ms_;
    return stats;
  }

  bool tracked = false;
  int inliers = 0;
  // The frame's pose relative to its reference keyframe, taken under the same lock as the pose
  // itself: a loop correction may move the map right after, and the relative pose follows it.
  TrajectoryRecord record;
  record.timestamp = data.timestamp;
  std::optional<Pose> velocity;
  {
    const Map::ReadLock lock = map_->LockForReading();
    ReplaceFusedPointsInLastFrame();
    if (state_ == TrackingState::kOk) RefreshLastFramePose();
    if (state_ == TrackingState::kOk) {
      const bool recently_relocalised = current_.id < last_relocalisation_frame_id_ + 2;
      const bool use_motion_model = velocity_ && !recently_relocalised;
      if (use_motion_model) tracked = TrackWithMotionModel();
      // After a failed prediction the camera may have jumped: then only a pose found by RANSAC
      // is trusted.
      if (!tracked) tracked = TrackReferenceKeyFrame(/*prediction_failed=*/use_motion_model);
    } else {
      stats.bridged = TrackThroughDropout();
      tracked = stats.bridged || Relocalise();
      stats.relocalised = tracked;
    }
    if (tracked) tracked = TrackLocalMap(&inliers);
    if (!tracked) stats.relocalised = stats.bridged = false;
    if (tracked) {
      record.reference = reference_keyframe_;
      record.T_cam_reference =
          Renormalised(*current_.T_cam_world * map_->KeyFramePose(reference_keyframe_).inverse());
      if (!trajectory_.empty() && trajectory_.back().reference != nullptr) {
        const TrajectoryRecord& previous = trajectory_.back();
        velocity = Renormalised(
            *current_.T_cam_world *
            (previous.T_cam_reference * map_->KeyFramePose(previous.reference)).inverse());
      }
    }
  }

  if (tracked) {
    state_ = TrackingState::kOk;
    velocity_ = velocity;
    velocity_at_loss_.reset();
    frames_lost_ = 0;
    bool need_keyframe = false;
    {
      const Map::ReadLock lock = map_->LockForReading();
      // Temporary points of the motion model are not part of the map (observations are map
      // data: read under the lock, the local mapper may be erasing some right now).
      for (auto& point : current_.map_points) {
        if (point != nullptr && point->observations.empty()) point = nullptr;
      }
      need_keyframe = NeedNewKeyFrame(inliers);
    }
    if (need_keyframe) {
      CreateNewKeyFrame(data, &record);
      stats.keyframe = true;
    }
    current_.DiscardOutliers();
    stats.matches = inliers;
    stats.dense_points = dense_points_;
  } else {
    if (state_ == TrackingState::kOk) velocity_at_loss_ = velocity_;
    ++frames_lost_;
    state_ = TrackingState::kLost;
    velocity_.reset();
    std::size_t keyframes = 0;
    {
      const Map::ReadLock lock = map_->LockForReading();
      keyframes = map_->KeyFrameCount();
    }
    if (!continues_map_ && static_cast<int>(keyframes) <= options_.reset_when_lost_with_keyframes) {
      StartNewMap();
      stats.new_map = true;
    }
  }

  trajectory_.push_back(record);
  if (state_ == TrackingState::kOk) last_ = current_;
  stats.state = state_;
  stats.inline_mapping_ms = sink_ms_;
  stats.tracking_ms = MillisecondsSince(tracking_start) - sink_ms_;
  return stats;
}

bool Tracker::Initialise(const FrameData& data, FrameTrackingStats* stats) {
  if (stats->features_with_depth < options_.min_initial_points) {
    trajectory_.push_back({data.timestamp, nullptr, Pose::Identity()});
    return false;
  }
  current_.T_cam_world = Pose::Identity();
  KeyFrame* keyframe = nullptr;
  {
    Map::WriteLock lock = map_->LockForWriting();
    auto created = std::make_shared<KeyFrame>(map_->NextKeyFrameId(), current_, ImagesOf(data),
                                              CurrentBagOfWords());
    keyframe = map_->AddKeyFrame(std::move(created), lock);
    for (std::size_t i = 0; i < current_.size(); ++i) {
      if (!current_.features->HasDepth(i)) continue;
      const Eigen::Vector3d p_world = current_.features->PointInCamera(i, calibration_->camera);
      current_.map_points[i] = map_->CreateMapPoint(p_world, keyframe, static_cast<int>(i), lock);
    }
  }
  reference_keyframe_ = keyframe;
  last_keyframe_ = keyframe;
  last_keyframe_frame_id_ = current_.id;
  current_.reference_keyframe = keyframe;
  UseAsDenseReference(keyframe);
  state_ = TrackingState::kOk;
  stats->keyframe = true;
  stats->new_map = true;
  stats->matches = 0;
  trajectory_.push_back({data.timestamp, keyframe, Pose::Identity()});
  last_ = current_;
  velocity_.reset();
  HandToSink(keyframe);
  return true;
}

void Tracker::StartNewMap() {
  {
    Map::WriteLock lock = map_->LockForWriting();
    map_->Clear(lock);
  }
  state_ = TrackingState::kNotInitialised;
  reference_keyframe_ = nullptr;
  last_keyframe_ = nullptr;
  dense_reference_keyframe_ = nullptr;
  velocity_.reset();
  velocity_at_loss_.reset();  // a dropout is never bridged into the new map
  frames_lost_ = 0;
  last_ = Frame();
  local_keyframes_.clear();
  local_points_.clear();
  // Frames tracked in the abandoned map have no relation to the new one.
  for (auto& record : trajectory_) record.reference = nullptr;
}

KeyFrameImages Tracker::ImagesOf(const FrameData& data) const {
  if (!options_.keep_keyframe_images) return {};
  return {data.rgb, data.depth, data.semantic_rgb, data.semantic_ids};
}

void Tracker::ReplaceFusedPointsInLastFrame() {
  for (auto& point : last_.map_points) {
    if (point == nullptr) continue;
    while (point->replaced_by != nullptr) point = point->replaced_by;
    if (point->bad && point->observations.empty() && point->id >= 0) point = nullptr;
  }
}

void Tracker::RefreshLastFramePose() {
  // The last frame follows its reference keyframe (local BA or a loop correction may have moved
  // it since).
  const TrajectoryRecord& record = trajectory_.back();
  if (record.reference != nullptr) {
    last_.T_cam_world = record.T_cam_reference * map_->KeyFramePose(record.reference);
  }
}

void Tracker::UpdateLastFrame() {
  // Temporary points from the last frame's close keypoints that have no map point: they are
  // matched by the motion model and help the pose, but never enter the map (ORB-SLAM's
  // "visual odometry" points for RGB-D).
  const FrameFeatures& features = *last_.features;
  const Pose T_world_last = last_.T_cam_world->inverse();
  int created = 0;
  for (std::size_t i : IndicesByDepth(features)) {
    const auto& existing = last_.map_points[i];
    if (existing == nullptr || existing->observations.empty()) {
      auto point = std::make_shared<MapPoint>(
          -1, T_world_last * features.PointInCamera(i, calibration_->camera), -1);
      // A header on the frame's descriptor row (shared, immutable data): no copy.
      point->descriptor = features.descriptors.row(static_cast<int>(i));
      last_.map_points[i] = std::move(point);
      last_.outlier[i] = false;
    }
    ++created;
    if (features.depth[i] > calibration_->th_depth && created > options_.new_close_points) break;
  }
}

void Tracker::UseAsDenseReference(KeyFrame* keyframe) {
  if (dense_sampler_ == nullptr) return;
  dense_reference_keyframe_ = keyframe;
  dense_reference_ = current_dense_;
  dense_sampler_->AddNormals(&dense_reference_);
}

int Tracker::OptimizeCurrentPose(bool with_dense) {
  std::vector<PoseObservation> observations;
  std::vector<std::size_t> indices;
  const FrameFeatures& features = *current_.features;
  for (std::size_t i = 0; i < current_.size(); ++i) {
    if (current_.map_points[i] == nullptr) continue;
    PoseObservation observation;
    observation.p_world = current_.map_points[i]->p_world;
    observation.pixel = features.undistorted[i].cast<double>();
    if (features.HasDepth(i)) {
      observation.u_right = features.u_right[i];
      observation.disparity_information = calibration_->DisparityInformation(features.depth[i]);
    }
    observation.information =
        calibration_->inverse_level_sigma2[static_cast<std::size_t>(features.keypoints[i].octave)];
    observations.push_back(observation);
    indices.push_back(i);
  }
  if (observations.size() < 3) return 0;
  Pose T_cam_world = *current_.T_cam_world;
  // The dense term, against the last keyframe's depth (culled keyframes have no reliable pose).
  std::optional<DenseDepthTerm> dense;
  if (with_dense && dense_reference_keyframe_ != nullptr && !dense_reference_keyframe_->bad) {
    dense.emplace();
    dense->source = &current_dense_;
    dense->reference = &dense_reference_;
    dense->T_reference_world = map_->KeyFramePose(dense_reference_keyframe_);
    dense->options = options_.dense;
  }
  PoseOptimizationResult result =
      OptimizePose(calibration_->intrinsics, &observations, &T_cam_world,
                   options_.pose_optimization, dense ? &*dense : nullptr);
  // Guard of the depth-aware weights: where the keypoints' depths disagree with the map (colour
  // and depth taken at different times in fast motion, keypoints on depth edges), their precise
  // weights can reject enough matches to lose the frame; then the frame is solved again from the
  // same start with ORB-SLAM's weighting, and the solve with more inliers is kept.
  if (calibration_->depth_weights && result.inliers < options_.min_inliers) {
    std::vector<PoseObservation> fallback = observations;
    for (PoseObservation& observation : fallback) {
      observation.disparity_information = 0.0;
      observation.outlier = false;
    }
    Pose fallback_pose = *current_.T_cam_world;
    const PoseOptimizationResult fallback_result =
        OptimizePose(calibration_->intrinsics, &fallback, &fallback_pose,
                     options_.pose_optimization, dense ? &*dense : nullptr);
    if (fallback_result.inliers > result.inliers) {
      observations = std::move(fallback);
      T_cam_world = fallback_pose;
      result = fallback_result;
    }
  }
  if (dense) dense_points_ = result.dense_correspondences;
  current_.T_cam_world = T_cam_world;
  for (std::size_t k = 0; k < indices.size(); ++k) {
    current_.outlier[indices[k]] = observations[k].outlier;
  }
  return result.inliers;
}

int Tracker::OptimizeAndKeepInliers() {
  OptimizeCurrentPose();
  current_.DiscardOutliers();
  int map_matches = 0;
  for (const auto& point : current_.map_points) {
    if (point != nullptr && !point->observations.empty()) ++map_matches;
  }
  return map_matches;
}

bool Tracker::TrackReferenceKeyFrame(bool prediction_failed) {
  // A culled reference hands over to its spanning-tree parent.
  while (reference_keyframe_->bad && reference_keyframe_->parent != nullptr) {
    reference_keyframe_ = reference_keyframe_->parent;
  }
  current_.ClearMatches();
  const int matches = SearchByDescriptors(*reference_keyframe_, 0.7f, &current_);
  spdlog::debug("frame {}: reference keyframe {}: {} matches", current_.id, reference_keyframe_->id,
                matches);
  if (matches < 15) return false;
  // Without a motion prior (the motion model failed: a jump, or the first frames) the last pose
  // can be far off, and the optimisation would settle in a wrong minimum: the pose starts from a
  // RANSAC PnP over the matches instead, and only its inliers are kept.
  current_.T_cam_world = last_.T_cam_world;
  constexpr int kMinPnpInliers = 20;
  const bool pnp = PoseFromPnpRansac(kMinPnpInliers);
  const int inliers = !pnp && prediction_failed ? 0 : OptimizeAndKeepInliers();
  spdlog::debug("frame {}: reference keyframe: PnP {}, {} inliers", current_.id,
                pnp ? "found" : "failed", inliers);
  return inliers >= 10;
}

bool Tracker::TrackWithMotionModel() {
  // Few matches in the window around the prediction mean the motion model is wrong (a jump, a
  // sudden turn). ORB-SLAM then searches a window twice as wide, where wrong matches can add up
  // to a consistent but wrong pose; here the reference-keyframe fallback takes over instead,
  // whose pose comes from RANSAC over descriptor matches and does not depend on the prediction.
  constexpr double kRadius = 15.0;
  return TrackFromPrediction(*velocity_ * *last_.T_cam_world, kRadius);
}

bool Tracker::TrackFromPrediction(const Pose& predicted, double radius) {
  UpdateLastFrame();
  current_.T_cam_world = predicted;
  current_.ClearMatches();
  const int matches = SearchByProjection(last_, radius, &current_);
  const int inliers = matches < 20 ? 0 : OptimizeAndKeepInliers();
  spdlog::debug("frame {}: prediction ({:.0f} px window) {} matches, {} inliers", current_.id,
                radius, matches, inliers);
  return inliers >= 10;
}

bool Tracker::TrackThroughDropout() {
  if (!velocity_at_loss_ || frames_lost_ > options_.max_dropout_frames || !last_.T_cam_world) {
    return false;
  }
  // The last tracked frame moved on at its velocity through the lost frames and this one.
  Pose predicted = *last_.T_cam_world;
  for (int k = 0; k <= frames_lost_; ++k) predicted = Renormalised(*velocity_at_loss_ * predicted);
  // The extrapolation's error grows with the frames lost: a wider window than the motion
  // model's; TrackLocalMap then asks for the relocalisation's inlier count.
  const double radius = std::min(15.0 * (1 + frames_lost_), 60.0);
  if (!TrackFromPrediction(predicted, radius)) return false;
  reference_keyframe_ = last_.reference_keyframe != nullptr && !last_.reference_keyframe->bad
                            ? last_.reference_keyframe
                            : reference_keyframe_;
  current_.reference_keyframe = reference_keyframe_;
  last_relocalisation_frame_id_ = current_.id;
  return true;
}

void Tracker::UpdateLocalMap() {
  // The odometry-horizon test hook: keyframes (and points) older than the newest N are left out.
  const std::int64_t oldest_id =
      options_.odometry_horizon_keyframes > 0 && last_keyframe_ != nullptr
          ? last_keyframe_->id - options_.odometry_horizon_keyframes + 1
          : std::numeric_limits<std::int64_t>::min();
  std::map<KeyFrame*, int, KeyFrameIdLess> votes;
  for (const auto& point : current_.map_points) {
    if (point == nullptr || point->bad) continue;
    for (const auto& [keyframe, index] : point->observations) {
      if (!keyframe->bad && keyframe->id >= oldest_id) ++votes[keyframe];
    }
  }
  if (votes.empty()) return;
  local_keyframes_.clear();
  KeyFrame* best = nullptr;
  int best_votes = 0;
  for (const auto& [keyframe, count] : votes) {
    local_keyframes_.push_back(keyframe);
    keyframe->track_reference_for_frame = current_.id;
    if (count > best_votes) {
      best_votes = count;
      best = keyframe;
    }
  }
  // Neighbours of the voters: one strong covisible keyframe, one child and the parent each
  // (ORB-SLAM's rule), up to 80 keyframes in all.
  constexpr std::size_t kMaxLocalKeyFrames = 80;
  const std::size_t voters = local_keyframes_.size();
  auto add = [&](KeyFrame* keyframe) {
    if (keyframe == nullptr || keyframe->bad || keyframe->id < oldest_id ||
        keyframe->track_reference_for_frame == current_.id) {
      return false;
    }
    keyframe->track_reference_for_frame = current_.id;
    local_keyframes_.push_back(keyframe);
    return true;
  };
  for (std::size_t k = 0; k < voters && local_keyframes_.size() < kMaxLocalKeyFrames; ++k) {
    KeyFrame* keyframe = local_keyframes_[k];
    for (KeyFrame* neighbour : keyframe->BestCovisibles(10)) {
      if (add(neighbour)) break;
    }
    for (KeyFrame* child : keyframe->children) {
      if (add(child)) break;
    }
    add(keyframe->parent);
  }
  reference_keyframe_ = best;
  current_.reference_keyframe = best;

  local_points_.clear();
  for (KeyFrame* keyframe : local_keyframes_) {
    for (const auto& point : keyframe->map_points) {
      if (point == nullptr || point->bad || point->track_reference_for_frame == current_.id ||
          point->first_keyframe_id < oldest_id) {
        continue;
      }
      point->track_reference_for_frame = current_.id;
      local_points_.push_back(point);
    }
  }
}

bool Tracker::TrackLocalMap(int* inliers) {
  UpdateLocalMap();
  for (const auto& point : current_.map_points) {
    if (point == nullptr || point->bad) continue;
    ++point->visible;
    point->last_frame_seen = current_.id;
  }
  std::vector<std::pair<std::shared_ptr<MapPoint>, PointProjection>> in_view;
  in_view.reserve(local_points_.size());
  const Eigen::Vector3d centre = current_.CameraCentre();
  for (const auto& point : local_points_) {
    if (point->last_frame_seen == current_.id || point->bad) continue;
    PointProjection projection;
    if (!ProjectIntoView(*point, *current_.T_cam_world, centre, *calibration_, &projection)) {
      continue;
    }
    ++point->visible;
    in_view.emplace_back(point, projection);
  }
  const bool recently_relocalised = current_.id < last_relocalisation_frame_id_ + 2;
  SearchLocalPoints(in_view, recently_relocalised ? 5.0 : 3.0, &current_);
  OptimizeCurrentPose(/*with_dense=*/true);
  *inliers = 0;
  for (std::size_t i = 0; i < current_.size(); ++i) {
    const auto& point = current_.map_points[i];
    if (point == nullptr) continue;
    if (current_.outlier[i]) {
      current_.map_points[i] = nullptr;
      current_.outlier[i] = false;
      continue;
    }
    ++point->found;
    if (!point->observations.empty()) ++*inliers;
  }
  const bool after_relocalisation =
      current_.id < last_relocalisation_frame_id_ + options_.max_frames_between_keyframes;
  spdlog::debug("frame {}: local map {} points in view, {} inliers{}", current_.id, in_view.size(),
                *inliers, after_relocalisation ? " (after relocalisation)" : "");
  if (after_relocalisation && *inliers < options_.min_inliers_after_relocalisation) return false;
  return *inliers >= options_.min_inliers;
}

bool Tracker::PoseFromPnpRansac(int min_inliers) {
  cv::Mat K;
  cv::eigen2cv(calibration_->camera.K(), K);
  std::vector<cv::Point3d> object_points;
  std::vector<cv::Point2d> image_points;
  std::vector<std::size_t> indices;
  for (std::size_t i = 0; i < current_.size(); ++i) {
    if (current_.map_points[i] == nullptr) continue;
    const Eigen::Vector3d& p = current_.map_points[i]->p_world;
    object_points.emplace_back(p.x(), p.y(), p.z());
    image_points.emplace_back(current_.features->undistorted[i].x(),
                              current_.features->undistorted[i].y());
    indices.push_back(i);
  }
  cv::Mat rvec;
  cv::Mat tvec;
  std::vector<int> pnp_inliers;
  const bool solved = cv::solvePnPRansac(object_points, image_points, K, cv::noArray(), rvec, tvec,
                                         false, 300, 4.0f, 0.99, pnp_inliers, cv::SOLVEPNP_EPNP);
  if (!solved || static_cast<int>(pnp_inliers.size()) < min_inliers) return false;
  std::vector<bool> keep(current_.size(), false);
  for (int k : pnp_inliers) keep[indices[static_cast<std::size_t>(k)]] = true;
  for (std::size_t i = 0; i < current_.size(); ++i) {
    if (!keep[i]) current_.map_points[i] = nullptr;
  }
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) R(r, col) = rotation.at<double>(r, col);
  }
  current_.T_cam_world =
      MakePose(R, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  return true;
}

std::shared_ptr<const features::BagOfWords> Tracker::CurrentBagOfWords() {
  if (vocabulary_ != nullptr && current_bow_ == nullptr) {
    current_bow_ = std::make_shared<const features::BagOfWords>(
        ComputeBagOfWords(*vocabulary_, *current_.features));
  }
  return current_bow_;
}

std::vector<KeyFrame*> Tracker::RelocalisationCandidates() {
  if (vocabulary_ != nullptr) {
    return map_->database().RelocalisationCandidates(CurrentBagOfWords()->words);
  }
  // Without a vocabulary: the keyframes whose thumbnails correlate best with the frame's.
  std::vector<std::pair<double, KeyFrame*>> ranked;
  for (KeyFrame* keyframe : map_->KeyFrames()) {
    ranked.emplace_back(current_.features->thumbnail.dot(keyframe->features->thumbnail), keyframe);
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second->id < b.second->id;
  });
  constexpr std::size_t kCandidates = 5;
  std::vector<KeyFrame*> candidates;
  for (std::size_t c = 0; c < std::min(kCandidates, ranked.size()); ++c) {
    candidates.push_back(ranked[c].second);
  }
  return candidates;
}

bool Tracker::Relocalise() {
  // Every candidate is tried and the pose with the most inliers wins, not the first that passes:
  // on repeated texture (stripes, tiles) one candidate's matches can agree on a pose shifted by
  // the pattern's period, with fewer inliers than the true pose gets from another candidate.
  std::optional<Frame> best;
  KeyFrame* best_candidate = nullptr;
  int best_inliers = 0;
  for (KeyFrame* candidate : RelocalisationCandidates()) {
    if (candidate->bad) continue;
    current_.ClearMatches();
    const int matches = vocabulary_ != nullptr
                            ? SearchByBow(*candidate, *CurrentBagOfWords(), 0.75f, &current_)
                            : SearchByDescriptors(*candidate, 0.75f, &current_);
    if (matches < 15) continue;
    if (!PoseFromPnpRansac(10)) continue;
    const int inliers = OptimizeCurrentPose();
    if (inliers < 10 || inliers <= best_inliers) continue;
    current_.DiscardOutliers();
    best = current_;
    best_candidate = candidate;
    best_inliers = inliers;
  }
  if (!best) return false;
  current_ = std::move(*best);
  reference_keyframe_ = best_candidate;
  current_.reference_keyframe = best_candidate;
  last_relocalisation_frame_id_ = current_.id;
  // The motion model restarts from here; TrackLocalMap decides whether this holds.
  last_.T_cam_world = current_.T_cam_world;
  return true;
}

bool Tracker::NeedNewKeyFrame(int inliers) const {
  const std::size_t keyframes = map_->KeyFrameCount();
  const int max_frames = options_.max_frames_between_keyframes;
  if (current_.id<last_relocalisation_frame_id_ + max_frames&& static_cast<int>(keyframes)>
          max_frames) {
    return false;
  }
  const int min_observations = keyframes <= 2 ? 2 : 3;
  const int reference_matches = reference_keyframe_->TrackedMapPoints(min_observations);
  const bool mapper_idle = sink_->AcceptsKeyFrames();

  int tracked_close = 0;
  int untracked_close = 0;
  const FrameFeatures& features = *current_.features;
  for (std::size_t i = 0; i < current_.size(); ++i) {
    if (!features.HasDepth(i) || features.depth[i] >= calibration_->th_depth) continue;
    if (current_.map_points[i] != nullptr && !current_.outlier[i]) {
      ++tracked_close;
    } else {
      ++untracked_close;
    }
  }
  const bool need_close = tracked_close < options_.min_tracked_close_points && untracked_close > 70;
  const double reference_ratio = keyframes < 2 ? 0.4 : 0.75;

  const bool c1a = current_.id >= last_keyframe_frame_id_ + max_frames;
  const bool c1b = mapper_idle;
  const bool c1c = inliers < reference_matches * 0.25 || need_close;
  const bool c2 = (inliers < reference_matches * reference_ratio || need_close) && inliers > 15;
  // Coverage of the dense map: far enough from the last keyframe, whatever the tracking.
  const bool c3 = MovedFarFromLastKeyFrame() && inliers > 15;
  if (!((c1a || c1b || c1c) && c2) && !c3) return false;
  if (mapper_idle) return true;
  sink_->InterruptBundleAdjustment();
  return sink_->QueuedKeyFrames() < 3;
}

bool Tracker::MovedFarFromLastKeyFrame() const {
  if (last_keyframe_ == nullptr || !current_.T_cam_world) return false;
  if (options_.coverage_translation <= 0.0 && options_.coverage_rotation_deg <= 0.0) return false;
  // The camera-to-camera motion from the last keyframe (the map lock is held by the caller).
  const Pose motion = *current_.T_cam_world * map_->KeyFramePose(last_keyframe_).inverse();
  const double translation = motion.translation().norm();
  const double rotation_deg =
      Eigen::AngleAxisd(Eigen::Matrix3d(motion.linear())).angle() * 180.0 / M_PI;
  return (options_.coverage_translation > 0.0 && translation >= options_.coverage_translation) ||
         (options_.coverage_rotation_deg > 0.0 && rotation_deg >= options_.coverage_rotation_deg);
}

void Tracker::CreateNewKeyFrame(const FrameData& data, TrajectoryRecord* record) {
  KeyFrame* keyframe = nullptr;
  std::vector<KeyFramePoseUpdate> drift_moves;
  {
    Map::WriteLock lock = map_->LockForWriting();
    // The map may have been corrected since the frame was tracked.
    current_.T_cam_world =
        Renormalised(record->T_cam_reference * map_->KeyFramePose(record->reference));
    auto created = std::make_shared<KeyFrame>(map_->NextKeyFrameId(), current_, ImagesOf(data),
                                              CurrentBagOfWords());
    for (std::size_t i = 0; i < current_.size(); ++i) {
      const auto& point = current_.map_points[i];
      if (point != nullptr && !current_.outlier[i] && !point->bad && !point->observations.empty()) {
        created->map_points[i] = point;
      }
    }
    keyframe = map_->AddKeyFrame(std::move(created), lock);
    const Pose T_world_cam = current_.T_cam_world->inverse();
    int close_points = 0;
    for (std::size_t i : IndicesByDepth(*current_.features)) {
      if (keyframe->map_points[i] == nullptr) {
        const Eigen::Vector3d p_world =
            T_world_cam * current_.features->PointInCamera(i, calibration_->camera);
        current_.map_points[i] = map_->CreateMapPoint(p_world, keyframe, static_cast<int>(i), lock);
        current_.outlier[i] = false;
      }
      ++close_points;
      if (current_.features->depth[i] > calibration_->th_depth &&
          close_points > options_.new_close_points) {
        break;
      }
    }
    for (const auto& point : keyframe->map_points) {
      if (point != nullptr && point->first_keyframe_id != keyframe->id) {
        map_->UpdatePointStatistics(point.get(), lock);
      }
    }
    map_->UpdateConnections(keyframe, lock);
    if (options_.drift_degrees_per_keyframe != 0.0) drift_moves = InjectDrift(keyframe, lock);
  }
  if (!drift_moves.empty()) sink_->KeyFramesMoved(drift_moves);
  reference_keyframe_ = keyframe;
  current_.reference_keyframe = keyframe;
  last_keyframe_ = keyframe;
  last_keyframe_frame_id_ = current_.id;
  UseAsDenseReference(keyframe);
  record->reference = keyframe;
  record->T_cam_reference = Pose::Identity();
  HandToSink(keyframe);
}

std::vector<KeyFramePoseUpdate> Tracker::InjectDrift(KeyFrame* newest, const Map::WriteLock& lock) {
  const std::int64_t first_moved = newest->id - 2 * options_.odometry_horizon_keyframes + 1;
  const Pose T_world_cam = newest->T_world_cam();
  const Eigen::Vector3d axis = T_world_cam.rotation() * Eigen::Vector3d::UnitY();
  const double angle = options_.drift_degrees_per_keyframe * 3.14159265358979323846 / 180.0;
  // p' = C p: a turn about the axis through the camera centre.
  Pose C = Pose::Identity();
  C.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  C.translation() = T_world_cam.translation() - C.linear() * T_world_cam.translation();
  std::vector<KeyFramePoseUpdate> moved;
  for (KeyFrame* keyframe : map_->KeyFrames()) {
    if (keyframe->id < first_moved) continue;
    keyframe->T_cam_world = keyframe->T_cam_world * C.inverse();
    if (keyframe != newest) moved.push_back({keyframe->id, keyframe->T_cam_world.inverse()});
  }
  AppendCulledFollowers(*map_, &moved);
  for (const auto& point : map_->MapPoints()) {
    if (point->first_keyframe_id < first_moved) continue;
    point->p_world = C * point->p_world;
    map_->UpdatePointGeometry(point.get(), lock);
  }
  current_.T_cam_world = *current_.T_cam_world * C.inverse();
  return moved;
}

void Tracker::HandToSink(KeyFrame* keyframe) {
  const auto start = std::chrono::steady_clock::now();
  sink_->InsertKeyFrame(keyframe);
  sink_ms_ += MillisecondsSince(start);
}

Trajectory Tracker::EstimatedTrajectory() const {
  const Map::ReadLock lock = map_->LockForReading();
  Trajectory trajectory;
  for (const TrajectoryRecord& record : trajectory_) {
    if (record.reference == nullptr) continue;
    const Pose T_cam_world = record.T_cam_reference * map_->KeyFramePose(record.reference);
    trajectory.push_back({record.timestamp, T_cam_world.inverse()});
  }
  return trajectory;
}

}  // namespace rgbds::slam

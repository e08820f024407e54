#include "rgbds/slam/local_mapper.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <Eigen/SVD>

#include "bundle_window.h"
#include "rgbds/core/error.h"
#include "rgbds/slam/orb_matcher.h"
#include "rgbds/slam/triangulation.h"

namespace rgbds::slam {
namespace {

bool Waiting(const std::function<bool()>& more_keyframes_waiting) {
  return more_keyframes_waiting && more_keyframes_waiting();
}

// Information-weighted squared reprojection error of p_world in a keyframe's keypoint, against
// the chi-square threshold of its kind (with or without depth).
bool ReprojectsWell(const KeyFrame& keyframe, std::size_t index, const Eigen::Vector3d& p_world) {
  const FrameCalibration& calibration = *keyframe.calibration;
  const RgbdIntrinsics& k = calibration.intrinsics;
  const Eigen::Vector3d p_cam = keyframe.T_cam_world * p_world;
  if (p_cam.z() <= 0.0) return false;
  const FrameFeatures& features = *keyframe.features;
  const double sigma2 =
      calibration.level_sigma2[static_cast<std::size_t>(features.keypoints[index].octave)];
  const Eigen::Vector2d pixel = calibration.camera.Project(p_cam);
  const double eu = pixel.x() - features.undistorted[index].x();
  const double ev = pixel.y() - features.undistorted[index].y();
  if (!features.HasDepth(index)) return eu * eu + ev * ev <= kChi2Mono * sigma2;
  const double er = pixel.x() - k.bf / p_cam.z() - features.u_right[index];
  return eu * eu + ev * ev + er * er <= kChi2Rgbd * sigma2;
}

}  // namespace

bool LocalMapper::BeyondHorizon(const KeyFrame* other, const KeyFrame* keyframe) const {
  return options_.horizon_keyframes > 0 && other->id <= keyframe->id - options_.horizon_keyframes;
}

void LocalMapperOptions::Check() const {
  RGBDS_CHECK(triangulation_neighbours >= 0 && fuse_neighbours >= 0 && fuse_second_neighbours >= 0,
              "local mapper neighbour counts are {}, {}, {}, expected >= 0",
              triangulation_neighbours, fuse_neighbours, fuse_second_neighbours);
  RGBDS_CHECK(fuse_radius > 0.0, "local mapper fuse_radius is {}, expected > 0", fuse_radius);
  RGBDS_CHECK(max_window_keyframes >= 0, "local mapper max_window_keyframes is {}, expected >= 0",
              max_window_keyframes);
  RGBDS_CHECK(min_found_ratio >= 0.0 && min_found_ratio <= 1.0,
              "local mapper min_found_ratio is {}, expected in [0, 1]", min_found_ratio);
  RGBDS_CHECK(redundant_ratio > 0.0 && redundant_ratio <= 1.0,
              "local mapper redundant_ratio is {}, expected in (0, 1]", redundant_ratio);
  RGBDS_CHECK(horizon_keyframes >= 0, "local mapper horizon_keyframes is {}, expected >= 0",
              horizon_keyframes);
  RGBDS_CHECK(redundant_observers >= 1, "local mapper redundant_observers is {}, expected >= 1",
              redundant_observers);
  bundle.Check();
}

LocalMapper::LocalMapper(const LocalMapperOptions& options, Map* map)
    : options_(options), map_(map) {
  options_.Check();
}

void LocalMapper::ProcessKeyFrame(KeyFrame* keyframe,
                                  const std::function<bool()>& more_keyframes_waiting,
                                  const std::atomic<bool>* abort_bundle) {
  const auto start = std::chrono::steady_clock::now();
  ++stats_.keyframes;
  {
    const Map::ReadLock lock = map_->LockForReading();
    if (keyframe->bad) return;
    for (const auto& point : keyframe->map_points) {
      if (point != nullptr && point->first_keyframe_id == keyframe->id) {
        recent_points_.push_back(point);
      }
    }
  }
  CullRecentPoints(keyframe);
  TriangulateWithNeighbours(keyframe);
  if (!Waiting(more_keyframes_waiting)) FuseWithNeighbours(keyframe);
  if (!Waiting(more_keyframes_waiting)) {
    if (options_.bundle_adjustment) RunBundleAdjustment(keyframe, abort_bundle);
    CullRedundantKeyFrames(keyframe);
  }
  stats_.milliseconds +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

void LocalMapper::CullRecentPoints(KeyFrame* keyframe) {
  Map::WriteLock lock = map_->LockForWriting();
  std::vector<std::shared_ptr<MapPoint>> kept;
  kept.reserve(recent_points_.size());
  for (const auto& point : recent_points_) {
    if (point->bad) continue;
    const std::int64_t age = keyframe->id - point->first_keyframe_id;
    if (point->FoundRatio() < options_.min_found_ratio ||
        (age >= 2 && point->observation_count <= options_.min_observations)) {
      map_->SetBad(point.get(), lock);
      ++stats_.culled_points;
    } else if (age < 3) {
      kept.push_back(point);
    }
  }
  recent_points_ = std::move(kept);
}

void LocalMapper::TriangulateWithNeighbours(KeyFrame* keyframe) {
  struct Candidate {
    KeyFrame* other;
    int index;
    int other_index;
    Eigen::Vector3d p_world;
  };
  std::vector<Candidate> candidates;
  {
    const Map::ReadLock lock = map_->LockForReading();
    const FrameCalibration& calibration = *keyframe->calibration;
    const double baseline = calibration.intrinsics.bf / calibration.intrinsics.fx;
    const double ratio_factor = 1.5 * calibration.scale_factor;
    const Eigen::Vector3d centre = keyframe->CameraCentre();
    for (KeyFrame* other :
         keyframe->BestCovisibles(static_cast<std::size_t>(options_.triangulation_neighbours))) {
      if (other->bad || BeyondHorizon(other, keyframe)) continue;
      const Eigen::Vector3d other_centre = other->CameraCentre();
      if ((other_centre - centre).norm() < baseline) continue;
      for (const auto& [i, j] : SearchForTriangulation(*keyframe, *other)) {
        const auto a = static_cast<std::size_t>(i);
        const auto b = static_cast<std::size_t>(j);
        const std::optional<Eigen::Vector3d> p_world =
            TriangulateRgbdPair(*keyframe, a, *other, b, baseline);
        if (!p_world || !ReprojectsWell(*keyframe, a, *p_world) ||
            !ReprojectsWell(*other, b, *p_world)) {
          continue;
        }
        // Scale consistency: the distance ratio must agree with the keypoints' level ratio.
        const double distance = (*p_world - centre).norm();
        const double other_distance = (*p_world - other_centre).norm();
        if (distance <= 0.0 || other_distance <= 0.0) continue;
        const double distance_ratio = other_distance / distance;
        const double level_ratio =
            calibration
                .scale_factors[static_cast<std::size_t>(keyframe->features->keypoints[a].octave)] /
            calibration
                .scale_factors[static_cast<std::size_t>(other->features->keypoints[b].octave)];
        if (distance_ratio * ratio_factor < level_ratio ||
            distance_ratio > level_ratio * ratio_factor) {
          continue;
        }
        candidates.push_back({other, i, j, *p_world});
      }
    }
  }
  if (candidates.empty()) return;
  Map::WriteLock lock = map_->LockForWriting();
  for (const Candidate& candidate : candidates) {
    if (keyframe->bad || candidate.other->bad) continue;
    if (keyframe->map_points[static_cast<std::size_t>(candidate.index)] != nullptr ||
        candidate.other->map_points[static_cast<std::size_t>(candidate.other_index)] != nullptr) {
      continue;  // taken meanwhile, or by an earlier candidate of another neighbour
    }
    auto point = map_->CreateMapPoint(candidate.p_world, keyframe, candidate.index, lock);
    map_->AddObservation(point, candidate.other, candidate.other_index, lock);
    map_->UpdatePointStatistics(point.get(), lock);
    recent_points_.push_back(point);
    ++stats_.triangulated_points;
  }
}

void LocalMapper::FuseWithNeighbours(KeyFrame* keyframe) {
  Map::WriteLock lock = map_->LockForWriting();
  if (keyframe->bad) return;
  std::vector<KeyFrame*> targets;
  for (KeyFrame* neighbour :
       keyframe->BestCovisibles(static_cast<std::size_t>(options_.fuse_neighbours))) {
    if (neighbour->bad || neighbour->fuse_target_for_keyframe == keyframe->id ||
        BeyondHorizon(neighbour, keyframe)) {
      continue;
    }
    neighbour->fuse_target_for_keyframe = keyframe->id;
    targets.push_back(neighbour);
  }
  const std::size_t first_ring = targets.size();
  for (std::size_t t = 0; t < first_ring; ++t) {
    for (KeyFrame* second :
         targets[t]->BestCovisibles(static_cast<std::size_t>(options_.fuse_second_neighbours))) {
      if (second->bad || second == keyframe || second->fuse_target_for_keyframe == keyframe->id ||
          BeyondHorizon(second, keyframe)) {
        continue;
      }
      second->fuse_target_for_keyframe = keyframe->id;
      targets.push_back(second);
    }
  }
  int fused = 0;
  const std::vector<std::shared_ptr<MapPoint>> own_points = keyframe->ValidMapPoints();
  for (KeyFrame* target : targets)
    fused += Fuse(target, own_points, options_.fuse_radius, map_, lock);
  std::vector<std::shared_ptr<MapPoint>> neighbour_points;
  for (KeyFrame* target : targets) {
    for (const auto& point : target->map_points) {
      if (point == nullptr || point->bad || point->fuse_candidate_for_keyframe == keyframe->id) {
        continue;
      }
      point->fuse_candidate_for_keyframe = keyframe->id;
      neighbour_points.push_back(point);
    }
  }
  fused += Fuse(keyframe, neighbour_points, options_.fuse_radius, map_, lock);
  stats_.fused_points += static_cast<std::size_t>(fused);
  for (const auto& point : keyframe->map_points) {
    if (point != nullptr && !point->bad) map_->UpdatePointStatistics(point.get(), lock);
  }
  map_->UpdateConnections(keyframe, lock);
}

void LocalMapper::RunBundleAdjustment(KeyFrame* keyframe, const std::atomic<bool>* abort_bundle) {
  BundleWindow window;
  RgbdIntrinsics intrinsics;
  {
    const Map::ReadLock lock = map_->LockForReading();
    if (keyframe->bad) return;
    intrinsics = keyframe->calibration->intrinsics;
    const std::int64_t mark = keyframe->id;
    std::vector<KeyFrame*> local{keyframe};
    keyframe->local_ba_for_keyframe = mark;
    for (KeyFrame* neighbour : keyframe->covisible_by_weight) {
      if (options_.max_window_keyframes > 0 &&
          static_cast<int>(local.size()) >= options_.max_window_keyframes) {
        break;
      }
      if (neighbour->bad || BeyondHorizon(neighbour, keyframe)) continue;
      neighbour->local_ba_for_keyframe = mark;
      local.push_back(neighbour);
    }
    std::vector<std::shared_ptr<MapPoint>> points;
    for (KeyFrame* member : local) {
      for (const auto& point : member->map_points) {
        if (point == nullptr || point->bad || point->local_ba_for_keyframe == mark) continue;
        point->local_ba_for_keyframe = mark;
        points.push_back(point);
      }
    }
    // Keyframes that see the window's points from outside it hold the gauge.
    std::vector<KeyFrame*> fixed;
    for (const auto& point : points) {
      for (const auto& [observer, index] : point->observations) {
        if (observer->bad || observer->local_ba_for_keyframe == mark ||
            observer->fixed_ba_for_keyframe == mark || BeyondHorizon(observer, keyframe)) {
          continue;
        }
        observer->fixed_ba_for_keyframe = mark;
        fixed.push_back(observer);
      }
    }
    window = MakeBundleWindow(*map_, local, fixed, std::move(points));
  }
  if (abort_bundle != nullptr && abort_bundle->load()) return;
  BundleAdjustmentOptions bundle = options_.bundle;
  bundle.abort = abort_bundle;
  const BundleAdjustmentResult result = LocalBundleAdjustment(intrinsics, &window.problem, bundle);
  ++stats_.bundle_adjustments;
  if (result.aborted) ++stats_.aborted_bundle_adjustments;

  std::vector<KeyFramePoseUpdate> updates;
  {
    Map::WriteLock lock = map_->LockForWriting();
    updates = ApplyBundleWindow(window, map_, lock);
  }
  if (on_pose_update_ && !updates.empty()) on_pose_update_(updates);
}

void LocalMapper::CullRedundantKeyFrames(KeyFrame* keyframe) {
  std::vector<KeyFrame*> redundant;
  {
    const Map::ReadLock lock = map_->LockForReading();
    for (KeyFrame* candidate : keyframe->covisible_by_weight) {
      if (candidate->bad || candidate == map_->FirstKeyFrame()) continue;
      const FrameCalibration& calibration = *candidate->calibration;
      const FrameFeatures& features = *candidate->features;
      int close_points = 0;
      int redundant_points = 0;
      for (std::size_t i = 0; i < candidate->map_points.size(); ++i) {
        const auto& point = candidate->map_points[i];
        if (point == nullptr || point->bad) continue;
        if (!features.HasDepth(i) || features.depth[i] > calibration.th_depth) continue;
        ++close_points;
        if (static_cast<int>(point->observations.size()) <= options_.redundant_observers) continue;
        const int level = features.keypoints[i].octave;
        int observers = 0;
        for (const auto& [observer, index] : point->observations) {
          if (observer == candidate || observer->bad) continue;
          if (observer->features->keypoints[static_cast<std::size_t>(index)].octave <= level + 1) {
            ++observers;
          }
          if (observers >= options_.redundant_observers) break;
        }
        if (observers >= options_.redundant_observers) ++redundant_points;
      }
      if (close_points > 0 && redundant_points > options_.redundant_ratio * close_points) {
        redundant.push_back(candidate);
      }
    }
  }
  if (redundant.empty()) return;
  Map::WriteLock lock = map_->LockForWriting();
  for (KeyFrame* candidate : redundant) {
    if (candidate->bad) continue;
    map_->SetBad(candidate, lock);
    ++stats_.culled_keyframes;
  }
}

}  // namespace rgbds::slam

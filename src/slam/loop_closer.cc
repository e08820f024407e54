#include "rgbds/slam/loop_closer.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <Eigen/Geometry>

#include "bundle_window.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"
#include "rgbds/core/thread_priority.h"
#include "rgbds/slam/global_bundle_adjustment.h"
#include "rgbds/slam/optim/pose_optimization.h"
#include "rgbds/slam/orb_matcher.h"

namespace rgbds::slam {
namespace {

double MillisecondsBetween(SteadyTime start, SteadyTime end) {
  return std::chrono::duration<double, std::milli>(end - start).count();
}

// How far apart two matched map points (each in its keyframe's camera) may be for the pair to
// support a loop transform: three standard deviations of a Kinect-like depth error at the larger
// depth (1.2 mm + 1.9 mm (z - 0.4 m)^2, for each of the two points) plus 1 cm for the points'
// own estimates.
double MatchTolerance(double za, double zb) {
  const double z = std::max(za, zb);
  const double sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
  return 0.01 + 3.0 * std::sqrt(2.0) * sigma;
}

double RotationDegrees(const Pose& T) {
  return Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / 3.14159265358979323846;
}

bool Intersects(const std::set<KeyFrame*, KeyFrameIdLess>& a,
                const std::set<KeyFrame*, KeyFrameIdLess>& b) {
  for (KeyFrame* keyframe : a) {
    if (b.count(keyframe) != 0) return true;
  }
  return false;
}

// The loop side's local map: the points of the keyframe and of its covisible keyframes.
std::vector<std::shared_ptr<MapPoint>> LocalMapPoints(KeyFrame* keyframe) {
  std::vector<KeyFrame*> keyframes = {keyframe};
  for (KeyFrame* neighbour : keyframe->covisible_by_weight) {
    if (!neighbour->bad) keyframes.push_back(neighbour);
  }
  std::set<const MapPoint*> seen;
  std::vector<std::shared_ptr<MapPoint>> points;
  for (KeyFrame* member : keyframes) {
    for (const auto& point : member->map_points) {
      if (point != nullptr && !point->bad && seen.insert(point.get()).second) {
        points.push_back(point);
      }
    }
  }
  return points;
}

}  // namespace

void LoopClosingOptions::Check() const {
  RGBDS_CHECK(min_map_keyframes >= 2, "loop closing min_map_keyframes is {}, expected >= 2",
              min_map_keyframes);
  RGBDS_CHECK(keyframes_between_loops >= 0,
              "loop closing keyframes_between_loops is {}, expected >= 0", keyframes_between_loops);
  RGBDS_CHECK(consistency_threshold >= 0, "loop closing consistency_threshold is {}, expected >= 0",
              consistency_threshold);
  RGBDS_CHECK(immediate_candidates >= 0 && immediate_confirmations >= 1,
              "loop closing immediate_candidates {} (expected >= 0) / immediate_confirmations {} "
              "(expected >= 1)",
              immediate_candidates, immediate_confirmations);
  RGBDS_CHECK(bow_ratio > 0.0f && bow_ratio <= 1.0f,
              "loop closing bow_ratio is {}, expected in (0, 1]", bow_ratio);
  RGBDS_CHECK(min_bow_matches >= 3 && min_pose_inliers >= 3 && min_loop_matches >= 3,
              "loop closing match thresholds are {}, {}, {}, expected >= 3", min_bow_matches,
              min_pose_inliers, min_loop_matches);
  RGBDS_CHECK(essential_min_weight >= 1, "loop closing essential_min_weight is {}, expected >= 1",
              essential_min_weight);
  ransac.Check();
  pose_graph.Check();
  global_bundle.Check();
}

LoopCloser::LoopCloser(const LoopClosingOptions& options, Map* map, LocalMappingControl* control)
    : options_(options), map_(map), control_(control) {
  options_.Check();
  RGBDS_CHECK(map_ != nullptr, "LoopCloser needs a map");
}

LoopCloser::~LoopCloser() { StopGlobalBundleAdjustment(); }

void LoopCloser::SetPoseUpdateCallback(LocalMapper::PoseUpdateCallback callback) {
  on_pose_update_ = std::move(callback);
}

LoopClosingStats LoopCloser::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

bool LoopCloser::GlobalBundleAdjustmentRunning() const { return global_bundle_running_; }

void LoopCloser::Report(const std::vector<KeyFramePoseUpdate>& updates) {
  if (on_pose_update_ && !updates.empty()) on_pose_update_(updates);
}

bool LoopCloser::ProcessKeyFrame(KeyFrame* keyframe) {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.keyframes;
    if (global_bundle_error_) std::rethrow_exception(global_bundle_error_);
  }
  const std::vector<Candidate> candidates = DetectCandidates(keyframe);
  if (candidates.empty()) return false;
  const SteadyTime start = std::chrono::steady_clock::now();
  Verified verified;
  const bool found = Verify(keyframe, candidates, &verified);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.verification_ms += MillisecondsBetween(start, std::chrono::steady_clock::now());
    if (!found) ++stats_.rejected_geometry;
  }
  if (!found) return false;
  Correct(keyframe, verified);
  return true;
}

std::vector<LoopCloser::Candidate> LoopCloser::DetectCandidates(KeyFrame* keyframe) {
  std::vector<Candidate> accepted;
  std::size_t returned = 0;
  double query_ms = 0.0;
  bool queried = false;
  {
    const Map::ReadLock lock = map_->LockForReading();
    if (keyframe->bad || keyframe->bow == nullptr) return {};
    if (static_cast<int>(map_->KeyFrameCount()) < options_.min_map_keyframes ||
        keyframe->id < last_loop_keyframe_id_ + options_.keyframes_between_loops) {
      return {};
    }
    // The place must look at least as similar as the keyframe's least similar neighbour.
    double min_score = 1.0;
    for (KeyFrame* neighbour : keyframe->covisible_by_weight) {
      if (neighbour->bad || neighbour->bow == nullptr) continue;
      min_score = std::min(
          min_score, features::Vocabulary::Score(keyframe->bow->words, neighbour->bow->words));
    }
    const SteadyTime start = std::chrono::steady_clock::now();
    const std::vector<KeyFrame*> candidates = map_->database().LoopCandidates(*keyframe, min_score);
    if (spdlog::should_log(spdlog::level::debug)) {
      std::string neighbours;
      for (const auto& [other, weight] : keyframe->connection_weights) {
        neighbours += fmt::format(" {}:{}", other->id, weight);
      }
      std::string found;
      for (KeyFrame* candidate : candidates) found += fmt::format(" {}", candidate->id);
      spdlog::debug("loop query keyframe {}: min score {:.4f}, candidates [{}], neighbours [{}]",
                    keyframe->id, min_score, found, neighbours);
    }
    query_ms = MillisecondsBetween(start, std::chrono::steady_clock::now());
    queried = true;
    returned = candidates.size();

    // Consistency: a candidate's group (it and its neighbours) must share a keyframe with a
    // group of the previous keyframe's candidates, for consistency_threshold keyframes in a row.
    std::vector<std::pair<std::set<KeyFrame*, KeyFrameIdLess>, int>> groups;
    std::vector<bool> continued(consistent_groups_.size(), false);
    for (KeyFrame* candidate : candidates) {
      std::set<KeyFrame*, KeyFrameIdLess> group = {candidate};
      for (const auto& [neighbour, weight] : candidate->connection_weights) group.insert(neighbour);
      bool consistent = false;
      bool enough = false;
      for (std::size_t g = 0; g < consistent_groups_.size(); ++g) {
        if (!Intersects(group, consistent_groups_[g].first)) continue;
        consistent = true;
        const int count = consistent_groups_[g].second + 1;
        if (!continued[g]) {
          groups.emplace_back(group, count);
          continued[g] = true;
        }
        if (count >= options_.consistency_threshold && !enough) {
          accepted.push_back({candidate, true});
          enough = true;
        }
      }
      if (!consistent) groups.emplace_back(std::move(group), 0);
    }
    consistent_groups_ = std::move(groups);
    // ORB-SLAM3's immediate check: the best database candidates are verified at once too, and
    // confirmed by the query's neighbours instead of by later keyframes (a loop seen only by the
    // last keyframes of a sequence would otherwise be missed).
    std::size_t immediate = 0;
    for (KeyFrame* candidate : candidates) {
      if (immediate >= static_cast<std::size_t>(options_.immediate_candidates)) break;
      const bool listed = std::any_of(accepted.begin(), accepted.end(),
                                      [&](const Candidate& c) { return c.keyframe == candidate; });
      if (!listed) accepted.push_back({candidate, false});
      ++immediate;
    }
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (queried) ++stats_.queries;
  stats_.query_ms += query_ms;
  stats_.candidates += returned;
  stats_.consistent_candidates += static_cast<std::size_t>(std::count_if(
      accepted.begin(), accepted.end(), [](const Candidate& c) { return c.consistent; }));
  return accepted;
}

bool LoopCloser::Verify(KeyFrame* keyframe, const std::vector<Candidate>& candidates,
                        Verified* verified) {
  for (const Candidate& entry : candidates) {
    KeyFrame* candidate = entry.keyframe;
    std::vector<std::shared_ptr<MapPoint>> matches;
    std::vector<Eigen::Vector3d> in_keyframe;
    std::vector<Eigen::Vector3d> in_candidate;
    std::vector<double> tolerance;
    std::vector<std::size_t> indices;
    Pose T_candidate_world;
    {
      const Map::ReadLock lock = map_->LockForReading();
      if (keyframe->bad || candidate->bad || candidate->bow == nullptr) continue;
      const int bow_matches = SearchByBow(*keyframe, *candidate, options_.bow_ratio, &matches);
      spdlog::debug("loop check {} -> {}: {} bag-of-words matches", keyframe->id, candidate->id,
                    bow_matches);
      if (bow_matches < options_.min_bow_matches) continue;
      T_candidate_world = candidate->T_cam_world;
      for (std::size_t i = 0; i < matches.size(); ++i) {
        const auto& own = keyframe->map_points[i];
        if (matches[i] == nullptr || own == nullptr || own->bad) continue;
        const Eigen::Vector3d a = keyframe->T_cam_world * own->p_world;
        const Eigen::Vector3d b = T_candidate_world * matches[i]->p_world;
        if (a.z() <= 0.0 || b.z() <= 0.0) continue;
        in_keyframe.push_back(a);
        in_candidate.push_back(b);
        tolerance.push_back(MatchTolerance(a.z(), b.z()));
        indices.push_back(i);
      }
    }
    if (static_cast<int>(indices.size()) < options_.ransac.min_inliers) continue;
    const RigidRegistration registration =
        RegisterRigidRansac(in_keyframe, in_candidate, tolerance, options_.ransac);
    spdlog::debug("loop check {} -> {}: {} bag-of-words matches with points, {} RANSAC inliers",
                  keyframe->id, candidate->id, indices.size(), registration.inlier_count);
    if (!registration.found) continue;
    std::vector<std::shared_ptr<MapPoint>> loop_matches(matches.size());
    for (std::size_t k = 0; k < indices.size(); ++k) {
      if (registration.inliers[k]) loop_matches[indices[k]] = matches[indices[k]];
    }
    // The keyframe's pose in the loop side's coordinates, refined on the loop side's points seen
    // in it (more of them found by projection first).
    Pose T_cam_world = registration.T_a_b * T_candidate_world;
    std::vector<PoseObservation> observations;
    std::vector<std::size_t> observed;
    const FrameCalibration& calibration = *keyframe->calibration;
    {
      const Map::ReadLock lock = map_->LockForReading();
      if (keyframe->bad || candidate->bad) continue;
      const FrameFeatures& features = *keyframe->features;  // released if culled: under the lock
      SearchByProjection(*keyframe, T_cam_world, candidate->ValidMapPoints(), 7.5, &loop_matches);
      for (std::size_t i = 0; i < loop_matches.size(); ++i) {
        if (loop_matches[i] == nullptr) continue;
        PoseObservation observation;
        observation.p_world = loop_matches[i]->p_world;
        observation.pixel = features.undistorted[i].cast<double>();
        if (features.HasDepth(i)) observation.u_right = features.u_right[i];
        observation.information =
            calibration
                .inverse_level_sigma2[static_cast<std::size_t>(features.keypoints[i].octave)];
        if (features.HasDepth(i)) {
          observation.disparity_information = calibration.DisparityInformation(features.depth[i]);
        }
        observations.push_back(observation);
        observed.push_back(i);
      }
    }
    const PoseOptimizationResult refined =
        OptimizePose(calibration.intrinsics, &observations, &T_cam_world);
    spdlog::debug("loop check {} -> {}: {} projected matches, {} pose inliers", keyframe->id,
                  candidate->id, observations.size(), refined.inliers);
    if (refined.inliers < options_.min_pose_inliers) continue;
    for (std::size_t k = 0; k < observed.size(); ++k) {
      if (observations[k].outlier) loop_matches[observed[k]] = nullptr;
    }
    std::vector<std::shared_ptr<MapPoint>> loop_points;
    int total = 0;
    {
      const Map::ReadLock lock = map_->LockForReading();
      if (keyframe->bad || candidate->bad) continue;
      loop_points = LocalMapPoints(candidate);
      SearchByProjection(*keyframe, T_cam_world, loop_points, 10.0, &loop_matches);
      for (const auto& point : loop_matches) total += point != nullptr ? 1 : 0;
    }
    spdlog::debug("loop check {} -> {}: {} matches with the loop side's local map", keyframe->id,
                  candidate->id, total);
    if (total < options_.min_loop_matches) continue;
    if (!entry.consistent) {
      // Confirmation by the query's best neighbours: moved by the same correction, each must
      // see the loop side's local map as well.
      int confirmed = 0;
      {
        const Map::ReadLock lock = map_->LockForReading();
        // Under the lock: local BA (and the tests' drift injection) move the query's pose.
        const Pose C = T_cam_world.inverse() * keyframe->T_cam_world;
        for (KeyFrame* neighbour :
             keyframe->BestCovisibles(static_cast<std::size_t>(options_.immediate_confirmations))) {
          if (neighbour->bad) continue;
          std::vector<std::shared_ptr<MapPoint>> neighbour_matches(neighbour->size());
          const int found = SearchByProjection(*neighbour, neighbour->T_cam_world * C.inverse(),
                                               loop_points, 10.0, &neighbour_matches);
          spdlog::debug("loop check {} -> {}: neighbour {} sees {} of the loop's points",
                        keyframe->id, candidate->id, neighbour->id, found);
          if (found >= options_.min_loop_matches) ++confirmed;
        }
      }
      if (confirmed < options_.immediate_confirmations) continue;
    }
    verified->loop = candidate;
    verified->T_cam_world = T_cam_world;
    verified->matches = std::move(loop_matches);
    verified->loop_points = std::move(loop_points);
    verified->match_count = total;
    return true;
  }
  return false;
}

void LoopCloser::Correct(KeyFrame* keyframe, const Verified& verified) {
  LoopClosure loop;
  loop.query_keyframe = keyframe->id;
  loop.loop_keyframe = verified.loop->id;
  loop.matches = verified.match_count;
  // A new loop makes a running global BA obsolete.
  StopGlobalBundleAdjustment();
  loop.correction_start = std::chrono::steady_clock::now();
  const ScopedLocalMappingPause pause(control_);

  // The searches first, under a read lock, with the poses the correction will give (the
  // tracker keeps its read access meanwhile); then the changes under a short write lock.
  std::vector<KeyFrame*> connected;
  Pose C;
  std::vector<std::vector<Fusion>> fusions;
  {
    const Map::ReadLock lock = map_->LockForReading();
    if (keyframe->bad || verified.loop->bad) return;
    connected.push_back(keyframe);
    for (KeyFrame* neighbour : keyframe->covisible_by_weight) {
      if (!neighbour->bad) connected.push_back(neighbour);
    }
    // The loop's correction as a world transform: old coordinates of the keyframe's side to the
    // loop side's (p' = C p, T' = T C^-1).
    C = verified.T_cam_world.inverse() * keyframe->T_cam_world;
    for (KeyFrame* member : connected) {
      fusions.push_back(
          FindFusions(*member, member->T_cam_world * C.inverse(), verified.loop_points, 4.0));
    }
  }
  loop.correction_metres = C.translation().norm();
  loop.correction_degrees = RotationDegrees(C);

  std::vector<KeyFrame*> vertices;
  std::vector<Pose> poses;
  std::vector<PoseGraphEdge> edges;
  std::vector<bool> fixed;
  {
    Map::WriteLock lock = map_->LockForWriting();
    const SteadyTime locked = std::chrono::steady_clock::now();
    struct AddLockedTime {
      LoopClosure* loop;
      SteadyTime since;
      ~AddLockedTime() {
        loop->write_locked_ms += MillisecondsBetween(since, std::chrono::steady_clock::now());
      }
    } add_locked_time{&loop, locked};
    if (keyframe->bad || verified.loop->bad) return;
    std::unordered_map<const KeyFrame*, Pose> uncorrected;
    std::set<const MapPoint*> moved;
    for (KeyFrame* member : connected) {
      if (member->bad) continue;
      uncorrected[member] = member->T_cam_world;
      member->T_cam_world = Renormalised(member->T_cam_world * C.inverse());
      for (const auto& point : member->map_points) {
        if (point == nullptr || point->bad || !moved.insert(point.get()).second) continue;
        point->p_world = C * point->p_world;
        point->normal = C.rotation() * point->normal;  // the range is kept: a rigid move
      }
    }
    // The loop's matches replace the keyframe's own points; the loop side's local map is fused
    // into every corrected keyframe.
    for (std::size_t i = 0; i < verified.matches.size(); ++i) {
      const std::shared_ptr<MapPoint>& loop_point = verified.matches[i];
      if (loop_point == nullptr || loop_point->bad) continue;
      const std::shared_ptr<MapPoint> own = keyframe->map_points[i];
      if (own != nullptr && !own->bad) {
        if (own != loop_point) map_->Replace(own.get(), loop_point, lock);
      } else if (loop_point->observations.count(keyframe) == 0) {
        map_->AddObservation(loop_point, keyframe, static_cast<int>(i), lock);
      }
    }
    for (std::size_t m = 0; m < connected.size(); ++m) {
      if (!connected[m]->bad) ApplyFusions(connected[m], fusions[m], map_, lock);
    }

    // New covisibility links across the loop.
    std::map<KeyFrame*, std::set<KeyFrame*, KeyFrameIdLess>, KeyFrameIdLess> loop_links;
    const std::set<KeyFrame*> connected_set(connected.begin(), connected.end());
    for (KeyFrame* member : connected) {
      if (member->bad) continue;
      std::set<KeyFrame*> before;
      for (const auto& [other, weight] : member->connection_weights) before.insert(other);
      map_->UpdateConnections(member, lock);
      for (const auto& [other, weight] : member->connection_weights) {
        if (before.count(other) == 0 && connected_set.count(other) == 0) {
          loop_links[member].insert(other);
        }
      }
    }
    keyframe->loop_edges.insert(verified.loop);
    verified.loop->loop_edges.insert(keyframe);

    // The essential graph: relative poses measured before the correction (the connected side's
    // uncorrected poses), loop links from the corrected ones.
    vertices = map_->KeyFrames();
    std::unordered_map<const KeyFrame*, int> index;
    for (KeyFrame* vertex : vertices) {
      index[vertex] = static_cast<int>(poses.size());
      poses.push_back(vertex->T_cam_world);
      fixed.push_back(vertex == verified.loop);
    }
    auto measured = [&](const KeyFrame* k) {
      const auto found = uncorrected.find(k);
      return found != uncorrected.end() ? found->second : k->T_cam_world;
    };
    std::set<std::pair<int, int>> added;
    auto add_edge = [&](KeyFrame* from, KeyFrame* to, bool corrected) {
      if (from->bad || to->bad || from == to) return;
      const int a = index.at(from);
      const int b = index.at(to);
      if (!added.insert({std::min(a, b), std::max(a, b)}).second) return;
      const Pose T_from_to = corrected ? from->T_cam_world * to->T_world_cam()
                                       : measured(from) * measured(to).inverse();
      edges.push_back({a, b, T_from_to, 1.0});
    };
    for (const auto& [member, links] : loop_links) {
      for (KeyFrame* other : links) {
        const bool the_loop = member == keyframe && other == verified.loop;
        const auto weight = member->connection_weights.find(other);
        const int w = weight != member->connection_weights.end() ? weight->second : 0;
        if (the_loop || w >= options_.essential_min_weight) add_edge(member, other, true);
      }
    }
    add_edge(keyframe, verified.loop, true);
    for (KeyFrame* vertex : vertices) {
      if (vertex->parent != nullptr) add_edge(vertex, vertex->parent, false);
      for (KeyFrame* other : vertex->loop_edges) add_edge(vertex, other, false);
      for (const auto& [other, weight] : vertex->connection_weights) {
        if (weight >= options_.essential_min_weight) add_edge(vertex, other, false);
      }
    }
  }
  loop.essential_graph_keyframes = static_cast<int>(vertices.size());
  loop.essential_graph_edges = static_cast<int>(edges.size());

  // Solved without the lock: the tracker goes on meanwhile (its new keyframes are not in the
  // graph and follow their parents when the result is applied).
  const SteadyTime solve_start = std::chrono::steady_clock::now();
  OptimizePoseGraph(edges, fixed, &poses, options_.pose_graph);
  loop.essential_graph_ms = MillisecondsBetween(solve_start, std::chrono::steady_clock::now());
  std::vector<KeyFramePoseUpdate> updates;
  {
    Map::WriteLock lock = map_->LockForWriting();
    const SteadyTime locked = std::chrono::steady_clock::now();
    std::unordered_map<const KeyFrame*, Pose> solved;
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      if (!vertices[v]->bad) solved[vertices[v]] = poses[v];
    }
    updates = ApplyCorrectedPoses(solved, {}, map_, lock);
    const double applied_ms = MillisecondsBetween(locked, std::chrono::steady_clock::now());
    spdlog::debug(
        "loop correction: essential graph applied under the write lock in {:.1f} ms "
        "(the loop's changes took {:.1f} ms)",
        applied_ms, loop.write_locked_ms);
    loop.write_locked_ms += applied_ms;
  }
  loop.correction_end = std::chrono::steady_clock::now();
  last_loop_keyframe_id_ = keyframe->id;
  consistent_groups_.clear();
  std::size_t loop_index = 0;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.loops.push_back(loop);
    loop_index = stats_.loops.size() - 1;
  }
  spdlog::info(
      "loop closed: keyframe {} with keyframe {} ({} matches, correction {:.3f} m / {:.2f} deg, "
      "essential graph {} keyframes {} edges in {:.1f} ms)",
      loop.query_keyframe, loop.loop_keyframe, loop.matches, loop.correction_metres,
      loop.correction_degrees, loop.essential_graph_keyframes, loop.essential_graph_edges,
      loop.essential_graph_ms);
  Report(updates);
  if (!options_.global_bundle_adjustment) return;
  abort_global_bundle_ = false;
  if (options_.background_global_bundle_adjustment) {
    StartGlobalBundleAdjustment(loop_index);
  } else {
    RunGlobalBundleAdjustment(loop_index);
  }
}

void LoopCloser::StartGlobalBundleAdjustment(std::size_t loop_index) {
  global_bundle_running_ = true;
  global_bundle_thread_ = std::thread([this, loop_index] {
    // Background work: tracking keeps the cores when they are busy.
    LowerCurrentThreadPriority(kBackgroundNice);
    try {
      RunGlobalBundleAdjustment(loop_index);
    } catch (...) {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      global_bundle_error_ = std::current_exception();
    }
    global_bundle_running_ = false;
  });
}

void LoopCloser::RunGlobalBundleAdjustment(std::size_t loop_index) {
  const SteadyTime start = std::chrono::steady_clock::now();
  BundleAdjustmentOptions options = options_.global_bundle;
  options.abort = &abort_global_bundle_;
  const GlobalBundleAdjustmentResult result = GlobalBundleAdjustment(map_, options, control_);
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    LoopClosure& loop = stats_.loops[loop_index];
    loop.global_bundle_start = start;
    loop.global_bundle_end = std::chrono::steady_clock::now();
    loop.global_bundle_aborted = result.solve.aborted;
    loop.global_bundle_applied = !result.solve.aborted;
  }
  if (!result.solve.aborted) {
    spdlog::info("global bundle adjustment after the loop: {} keyframes, {} points in {:.0f} ms",
                 result.keyframes, result.points,
                 MillisecondsBetween(start, std::chrono::steady_clock::now()));
    Report(result.updates);
  }
}

void LoopCloser::StopGlobalBundleAdjustment() {
  abort_global_bundle_ = true;
  if (global_bundle_thread_.joinable()) global_bundle_thread_.join();
}

void LoopCloser::WaitForGlobalBundleAdjustment() {
  if (global_bundle_thread_.joinable()) global_bundle_thread_.join();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (global_bundle_error_) std::rethrow_exception(global_bundle_error_);
}

}  // namespace rgbds::slam

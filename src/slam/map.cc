#include "rgbds/slam/map.h"

#include <algorithm>
#include <limits>
#include <utility>

#include "rgbds/core/error.h"
#include "rgbds/features/feature_matching.h"

namespace rgbds::slam {
namespace {

// An observation with depth constrains the point in 3D and counts twice (as in ORB-SLAM).
int ObservationWeight(const KeyFrame& keyframe, int index) {
  return keyframe.features->HasDepth(static_cast<std::size_t>(index)) ? 2 : 1;
}

void SortCovisibles(KeyFrame* keyframe) {
  std::vector<std::pair<int, KeyFrame*>> by_weight;
  by_weight.reserve(keyframe->connection_weights.size());
  for (const auto& [other, weight] : keyframe->connection_weights)
    by_weight.emplace_back(weight, other);
  std::sort(by_weight.begin(), by_weight.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second->id < b.second->id;
  });
  keyframe->covisible_by_weight.clear();
  for (const auto& entry : by_weight) keyframe->covisible_by_weight.push_back(entry.second);
}

}  // namespace

void Map::CheckLock(const WriteLock& lock) const {
  RGBDS_CHECK(lock.owns_lock() && lock.mutex() == &mutex_,
              "map change without holding this map's write lock");
}

KeyFrame* Map::AddKeyFrame(std::shared_ptr<KeyFrame> keyframe, const WriteLock& lock) {
  CheckLock(lock);
  KeyFrame* raw = keyframe.get();
  RGBDS_CHECK(keyframes_.count(raw->id) == 0, "keyframe id {} added twice", raw->id);
  keyframes_.emplace(raw->id, std::move(keyframe));
  if (first_keyframe_ == nullptr) first_keyframe_ = raw;
  database_.Add(raw);
  for (std::size_t i = 0; i < raw->map_points.size(); ++i) {
    const std::shared_ptr<MapPoint>& point = raw->map_points[i];
    if (point == nullptr || point->bad) {
      raw->map_points[i] = nullptr;
      continue;
    }
    const auto existing = point->observations.find(raw);
    if (existing != point->observations.end()) {
      // Already registered (a point created for this keyframe), or the same point matched to
      // two keypoints of the frame: keep the first.
      if (existing->second != static_cast<int>(i)) raw->map_points[i] = nullptr;
      continue;
    }
    point->observations.emplace(raw, static_cast<int>(i));
    point->observation_count += ObservationWeight(*raw, static_cast<int>(i));
  }
  ++version_;
  return raw;
}

std::shared_ptr<MapPoint> Map::CreateMapPoint(const Eigen::Vector3d& p_world, KeyFrame* keyframe,
                                              int index, const WriteLock& lock) {
  CheckLock(lock);
  auto point = std::make_shared<MapPoint>(next_point_id_++, p_world, keyframe->id);
  point->reference_keyframe = keyframe;
  points_.emplace(point->id, point);
  AddObservation(point, keyframe, index, lock);
  UpdatePointStatistics(point.get(), lock);
  return point;
}

void Map::AddObservation(const std::shared_ptr<MapPoint>& point, KeyFrame* keyframe, int index,
                         const WriteLock& lock) {
  CheckLock(lock);
  if (point->observations.count(keyframe) != 0) return;
  point->observations.emplace(keyframe, index);
  point->observation_count += ObservationWeight(*keyframe, index);
  keyframe->map_points[static_cast<std::size_t>(index)] = point;
  if (points_.count(point->id) == 0 && !point->bad) points_.emplace(point->id, point);
  ++version_;
}

void Map::EraseObservation(MapPoint* point, KeyFrame* keyframe, const WriteLock& lock) {
  CheckLock(lock);
  auto found = point->observations.find(keyframe);
  if (found == point->observations.end()) return;
  const int index = found->second;
  point->observation_count -= ObservationWeight(*keyframe, index);
  point->observations.erase(found);
  if (keyframe->map_points[static_cast<std::size_t>(index)].get() == point) {
    keyframe->map_points[static_cast<std::size_t>(index)] = nullptr;
  }
  if (point->reference_keyframe == keyframe) {
    point->reference_keyframe =
        point->observations.empty() ? nullptr : point->observations.begin()->first;
  }
  ++version_;
  if (point->observation_count <= 2) SetBad(point, lock);
}

void Map::SetBad(MapPoint* point, const WriteLock& lock) {
  CheckLock(lock);
  point->bad = true;
  for (const auto& [keyframe, index] : point->observations) {
    if (keyframe->map_points[static_cast<std::size_t>(index)].get() == point) {
      keyframe->map_points[static_cast<std::size_t>(index)] = nullptr;
    }
  }
  point->observations.clear();
  point->observation_count = 0;
  points_.erase(point->id);
  ++version_;
}

void Map::Replace(MapPoint* old_point, const std::shared_ptr<MapPoint>& new_point,
                  const WriteLock& lock) {
  CheckLock(lock);
  if (old_point == new_point.get() || old_point->bad) return;
  const auto observations = old_point->observations;
  old_point->observations.clear();
  old_point->observation_count = 0;
  for (const auto& [keyframe, index] : observations) {
    if (new_point->observations.count(keyframe) == 0) {
      keyframe->map_points[static_cast<std::size_t>(index)] = new_point;
      new_point->observations.emplace(keyframe, index);
      new_point->observation_count += ObservationWeight(*keyframe, index);
    } else {
      keyframe->map_points[static_cast<std::size_t>(index)] = nullptr;
    }
  }
  new_point->found += old_point->found.load();
  new_point->visible += old_point->visible.load();
  old_point->bad = true;
  old_point->replaced_by = new_point;
  points_.erase(old_point->id);
  UpdatePointStatistics(new_point.get(), lock);
  ++version_;
}

void Map::UpdatePointStatistics(MapPoint* point, const WriteLock& lock) {
  CheckLock(lock);
  if (point->bad || point->observations.empty()) return;
  // Representative descriptor: the one with the least median distance to the others.
  std::vector<const std::uint8_t*> descriptors;
  descriptors.reserve(point->observations.size());
  for (const auto& [keyframe, index] : point->observations) {
    descriptors.push_back(keyframe->features->descriptors.ptr<std::uint8_t>(index));
  }
  const std::size_t n = descriptors.size();
  std::size_t best = 0;
  int best_median = std::numeric_limits<int>::max();
  std::vector<int> distances(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      distances[j] = features::HammingDistance(descriptors[i], descriptors[j]);
    }
    std::nth_element(distances.begin(), distances.begin() + (n - 1) / 2, distances.end());
    const int median = distances[(n - 1) / 2];
    if (median < best_median) {
      best_median = median;
      best = i;
    }
  }
  cv::Mat(1, 32, CV_8U, const_cast<std::uint8_t*>(descriptors[best])).copyTo(point->descriptor);
  UpdatePointGeometry(point, lock);
}

void Map::UpdatePointGeometry(MapPoint* point, const WriteLock& lock) {
  CheckLock(lock);
  if (point->bad || point->observations.empty()) return;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (const auto& [keyframe, index] : point->observations) {
    const Eigen::Vector3d ray = point->p_world - keyframe->CameraCentre();
    if (ray.norm() > 0.0) normal += ray.normalized();
  }
  if (normal.norm() > 0.0) point->normal = normal.normalized();

  KeyFrame* reference = point->reference_keyframe;
  if (reference == nullptr || point->observations.count(reference) == 0) {
    reference = point->observations.begin()->first;
    point->reference_keyframe = reference;
  }
  const FrameCalibration& calibration = *reference->calibration;
  const int level =
      reference->features->keypoints[static_cast<std::size_t>(point->observations.at(reference))]
          .octave;
  const double distance = (point->p_world - reference->CameraCentre()).norm();
  point->max_distance = distance * calibration.scale_factors[static_cast<std::size_t>(level)];
  point->min_distance = point->max_distance / calibration.scale_factors.back();
}

void Map::UpdateConnections(KeyFrame* keyframe, const WriteLock& lock) {
  CheckLock(lock);
  std::map<KeyFrame*, int, KeyFrameIdLess> counts;
  for (const auto& point : keyframe->map_points) {
    if (point == nullptr || point->bad) continue;
    for (const auto& [other, index] : point->observations) {
      if (other != keyframe && !other->bad) ++counts[other];
    }
  }
  if (counts.empty()) return;
  KeyFrame* strongest = nullptr;
  int strongest_weight = 0;
  std::map<KeyFrame*, int, KeyFrameIdLess> edges;
  for (const auto& [other, weight] : counts) {
    if (weight > strongest_weight) {
      strongest_weight = weight;
      strongest = other;
    }
    if (weight >= KeyFrame::kCovisibilityMinWeight) edges.emplace(other, weight);
  }
  if (edges.empty()) edges.emplace(strongest, strongest_weight);
  // Edges that fell below the threshold are removed from the former neighbours too.
  for (const auto& [other, weight] : keyframe->connection_weights) {
    if (edges.count(other) == 0) {
      other->connection_weights.erase(keyframe);
      SortCovisibles(other);
    }
  }
  for (const auto& [other, weight] : edges) {
    other->connection_weights[keyframe] = weight;
    SortCovisibles(other);
  }
  keyframe->connection_weights = std::move(edges);
  SortCovisibles(keyframe);
  if (keyframe->parent == nullptr && keyframe != first_keyframe_) {
    keyframe->parent = keyframe->covisible_by_weight.front();
    keyframe->parent->children.insert(keyframe);
  }
  ++version_;
}

void Map::SetBad(KeyFrame* keyframe, const WriteLock& lock) {
  CheckLock(lock);
  if (keyframe == first_keyframe_ || keyframe->bad || !keyframe->loop_edges.empty()) return;
  database_.Erase(keyframe);
  for (const auto& [other, weight] : keyframe->connection_weights) {
    other->connection_weights.erase(keyframe);
    SortCovisibles(other);
  }
  for (std::size_t i = 0; i < keyframe->map_points.size(); ++i) {
    if (keyframe->map_points[i] != nullptr) {
      const std::shared_ptr<MapPoint> point = keyframe->map_points[i];
      EraseObservation(point.get(), keyframe, lock);
    }
  }
  keyframe->connection_weights.clear();
  keyframe->covisible_by_weight.clear();

  // Reattach the children: repeatedly give the child with the strongest edge to a keyframe
  // already in the tree (the parent, or a child reattached before) that keyframe as its parent.
  std::set<KeyFrame*, KeyFrameIdLess> candidates;
  if (keyframe->parent != nullptr) candidates.insert(keyframe->parent);
  std::set<KeyFrame*, KeyFrameIdLess> children = keyframe->children;
  while (!children.empty()) {
    KeyFrame* best_child = nullptr;
    KeyFrame* best_parent = nullptr;
    int best_weight = -1;
    for (KeyFrame* child : children) {
      for (const auto& [other, weight] : child->connection_weights) {
        if (candidates.count(other) != 0 && weight > best_weight) {
          best_weight = weight;
          best_child = child;
          best_parent = other;
        }
      }
    }
    if (best_child == nullptr) break;
    best_child->parent = best_parent;
    best_parent->children.insert(best_child);
    candidates.insert(best_child);
    children.erase(best_child);
  }
  for (KeyFrame* child : children) {
    child->parent = keyframe->parent;
    if (keyframe->parent != nullptr) keyframe->parent->children.insert(child);
  }
  keyframe->children.clear();
  if (keyframe->parent != nullptr) {
    keyframe->parent->children.erase(keyframe);
    keyframe->T_cam_parent = Renormalised(keyframe->T_cam_world * keyframe->parent->T_world_cam());
  }
  keyframe->bad = true;
  keyframe->ReleaseMatchingData();
  if (keyframe->pose_followed) followed_culled_.push_back(keyframe);
  auto found = keyframes_.find(keyframe->id);
  if (found != keyframes_.end()) {
    culled_keyframes_.push_back(std::move(found->second));
    keyframes_.erase(found);
  }
  ++version_;
}

void Map::Clear(const WriteLock& lock) {
  CheckLock(lock);
  for (auto& [id, point] : points_) {
    point->bad = true;
    point->observations.clear();
    point->observation_count = 0;
  }
  points_.clear();
  // The old keyframes are flagged bad and disconnected, so that a local mapper still working on
  // one of them adds nothing to the new map.
  for (auto& [id, keyframe] : keyframes_) {
    keyframe->bad = true;
    keyframe->connection_weights.clear();
    keyframe->covisible_by_weight.clear();
    keyframe->children.clear();
    keyframe->parent = nullptr;
    std::fill(keyframe->map_points.begin(), keyframe->map_points.end(), nullptr);
    culled_keyframes_.push_back(std::move(keyframe));
  }
  keyframes_.clear();
  database_.Clear();
  // The abandoned map's culled keyframes hang from no keyframe of the new one.
  followed_culled_.clear();
  first_keyframe_ = nullptr;
  ++version_;
}

void Map::RestoreKeyFrame(std::shared_ptr<KeyFrame> keyframe, const WriteLock& lock) {
  CheckLock(lock);
  const std::int64_t id = keyframe->id;
  bool known = keyframes_.count(id) != 0;
  for (const auto& culled : culled_keyframes_) {
    // Keyframes of a map that Clear() abandoned (no parent) belong to no map: their ids recur.
    known = known || (culled->id == id && culled->parent != nullptr);
  }
  RGBDS_CHECK(!known, "restoring keyframe {}: the map already has a keyframe with that id", id);
  if (keyframe->bad) {
    keyframe->ReleaseMatchingData();  // maps saved before culled keyframes were released
    culled_keyframes_.push_back(std::move(keyframe));
  } else {
    database_.Add(keyframe.get());
    keyframes_.emplace(id, std::move(keyframe));
  }
  ++version_;
}

void Map::RestoreMapPoint(std::shared_ptr<MapPoint> point, const WriteLock& lock) {
  CheckLock(lock);
  RGBDS_CHECK(!point->bad, "restoring map point {}: it is flagged bad", point->id);
  RGBDS_CHECK(points_.count(point->id) == 0,
              "restoring map point {}: the map already has a point with that id", point->id);
  points_.emplace(point->id, std::move(point));
  ++version_;
}

void Map::RestoreRootAndIds(KeyFrame* first_keyframe, std::int64_t next_keyframe_id,
                            std::int64_t next_point_id, const WriteLock& lock) {
  CheckLock(lock);
  first_keyframe_ = first_keyframe;
  if (next_keyframe_id > next_keyframe_id_) next_keyframe_id_ = next_keyframe_id;
  next_point_id_ = std::max(next_point_id_, next_point_id);
  ++version_;
}

void Map::FollowPose(KeyFrame* keyframe, const WriteLock& lock) {
  CheckLock(lock);
  if (keyframe->pose_followed) return;
  keyframe->pose_followed = true;
  if (keyframe->bad) followed_culled_.push_back(keyframe);
}

std::vector<KeyFrame*> Map::CulledKeyFrames() const {
  std::vector<KeyFrame*> result;
  for (const auto& keyframe : culled_keyframes_) {
    // Keyframes of a map that was cleared have no parent: they belong to no map any more.
    if (keyframe->parent != nullptr) result.push_back(keyframe.get());
  }
  std::sort(result.begin(), result.end(), KeyFrameIdLess{});
  return result;
}

std::vector<KeyFrame*> Map::KeyFrames() const {
  std::vector<KeyFrame*> result;
  result.reserve(keyframes_.size());
  for (const auto& [id, keyframe] : keyframes_) result.push_back(keyframe.get());
  return result;
}

std::vector<std::shared_ptr<MapPoint>> Map::MapPoints() const {
  std::vector<std::shared_ptr<MapPoint>> result;
  result.reserve(points_.size());
  for (const auto& [id, point] : points_) result.push_back(point);
  return result;
}

Pose Map::KeyFramePose(const KeyFrame* keyframe) const {
  Pose T_cam_current = Pose::Identity();
  const KeyFrame* current = keyframe;
  while (current->bad && current->parent != nullptr) {
    T_cam_current = T_cam_current * current->T_cam_parent;
    current = current->parent;
  }
  return current == keyframe ? current->T_cam_world
                             : Renormalised(T_cam_current * current->T_cam_world);
}

}  // namespace rgbds::slam

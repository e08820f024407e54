#include "rgbds/slam/orb_matcher.h"

#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include "rgbds/features/feature_matching.h"

namespace rgbds::slam {
namespace {

using features::BestTwoMatches;
using features::HammingDistance;
using features::kHammingThresholdHigh;
using features::kHammingThresholdLow;
using features::RotationHistogram;

const std::uint8_t* Descriptor(const FrameFeatures& features, std::size_t index) {
  return features.descriptors.ptr<std::uint8_t>(static_cast<int>(index));
}

// A keypoint is free when no map point with observations claims it yet.
bool IsFree(const Frame& frame, std::size_t index) {
  const auto& point = frame.map_points[index];
  return point == nullptr || point->observations.empty();
}

void RemoveInconsistentRotations(const RotationHistogram& histogram, Frame* current, int* count) {
  for (int index : histogram.Inconsistent()) {
    if (current->map_points[static_cast<std::size_t>(index)] != nullptr) {
      current->map_points[static_cast<std::size_t>(index)] = nullptr;
      --*count;
    }
  }
}

}  // namespace

bool ProjectIntoView(const MapPoint& point, const Pose& T_cam_world,
                     const FrameCalibration& calibration, PointProjection* projection) {
  return ProjectIntoView(point, T_cam_world, T_cam_world.inverse().translation(), calibration,
                         projection);
}

bool ProjectIntoView(const MapPoint& point, const Pose& T_cam_world, const Eigen::Vector3d& centre,
                     const FrameCalibration& calibration, PointProjection* projection) {
  const Eigen::Vector3d p_cam = T_cam_world * point.p_world;
  if (p_cam.z() <= 0.0) return false;
  const RgbdIntrinsics& k = calibration.intrinsics;
  const Eigen::Vector2d pixel = calibration.camera.Project(p_cam);
  if (!calibration.bounds.Contains(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()))) {
    return false;
  }
  const Eigen::Vector3d ray = point.p_world - centre;
  const double distance = ray.norm();
  if (distance < 0.8 * point.min_distance || distance > 1.2 * point.max_distance) return false;
  const double view_cos = ray.dot(point.normal) / distance;
  if (view_cos < 0.5) return false;
  projection->pixel = pixel;
  projection->u_right = pixel.x() - k.bf / p_cam.z();
  projection->level =
      point.PredictLevel(distance, calibration.log_scale_factor, calibration.levels);
  projection->view_cos = view_cos;
  return true;
}

int SearchByProjection(const Frame& last, double radius_factor, Frame* current) {
  const FrameCalibration& calibration = *current->calibration;
  const RgbdIntrinsics& k = calibration.intrinsics;
  const Pose& T_cw = *current->T_cam_world;
  // The current camera centre in the last camera: moving along the optical axis by more than a
  // baseline changes the scale at which points are seen.
  const Eigen::Vector3d t_last_current = *last.T_cam_world * current->CameraCentre();
  const double baseline = k.bf / k.fx;
  const bool forward = t_last_current.z() > baseline;
  const bool backward = -t_last_current.z() > baseline;

  RotationHistogram histogram;
  int matches = 0;
  const FrameFeatures& current_features = *current->features;
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < last.size(); ++i) {
    const auto& point = last.map_points[i];
    if (point == nullptr || last.outlier[i]) continue;
    const Eigen::Vector3d p_cam = T_cw * point->p_world;
    if (p_cam.z() <= 0.0) continue;
    const Eigen::Vector2d pixel = calibration.camera.Project(p_cam);
    if (!calibration.bounds.Contains(static_cast<float>(pixel.x()),
                                     static_cast<float>(pixel.y()))) {
      continue;
    }
    const int last_level = last.features->keypoints[i].octave;
    const double radius =
        radius_factor * calibration.scale_factors[static_cast<std::size_t>(last_level)];
    int min_level = last_level - 1;
    int max_level = last_level + 1;
    if (forward) {
      min_level = last_level;
      max_level = -1;
    } else if (backward) {
      min_level = 0;
      max_level = last_level;
    }
    current_features.grid.InArea(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()),
                                 static_cast<float>(radius), min_level, max_level, &candidates);
    if (candidates.empty()) continue;
    const double u_right = pixel.x() - k.bf / p_cam.z();
    const std::uint8_t* descriptor = point->descriptor.ptr<std::uint8_t>();
    int best_distance = 256;
    int best_index = -1;
    for (std::size_t candidate : candidates) {
      if (!IsFree(*current, candidate)) continue;
      if (current_features.HasDepth(candidate) &&
          std::abs(u_right - current_features.u_right[candidate]) > radius) {
        continue;
      }
      const int distance = HammingDistance(descriptor, Descriptor(current_features, candidate));
      if (distance < best_distance) {
        best_distance = distance;
        best_index = static_cast<int>(candidate);
      }
    }
    if (best_index < 0 || best_distance > kHammingThresholdHigh) continue;
    current->map_points[static_cast<std::size_t>(best_index)] = point;
    ++matches;
    histogram.Add(last.features->keypoints[i].angle,
                  current_features.keypoints[static_cast<std::size_t>(best_index)].angle,
                  best_index);
  }
  RemoveInconsistentRotations(histogram, current, &matches);
  return matches;
}

int SearchLocalPoints(
    const std::vector<std::pair<std::shared_ptr<MapPoint>, PointProjection>>& points,
    double radius_factor, Frame* current) {
  const FrameCalibration& calibration = *current->calibration;
  const FrameFeatures& current_features = *current->features;
  int matches = 0;
  std::vector<std::size_t> candidates;
  for (const auto& [point, projection] : points) {
    if (point->bad) continue;
    const double window = projection.view_cos > 0.998 ? 2.5 : 4.0;
    const double radius = radius_factor * window *
                          calibration.scale_factors[static_cast<std::size_t>(projection.level)];
    current_features.grid.InArea(
        static_cast<float>(projection.pixel.x()), static_cast<float>(projection.pixel.y()),
        static_cast<float>(radius), projection.level - 1, projection.level, &candidates);
    if (candidates.empty()) continue;
    const std::uint8_t* descriptor = point->descriptor.ptr<std::uint8_t>();
    BestTwoMatches best;
    for (std::size_t candidate : candidates) {
      if (!IsFree(*current, candidate)) continue;
      if (current_features.HasDepth(candidate) &&
          std::abs(projection.u_right - current_features.u_right[candidate]) > radius) {
        continue;
      }
      best.Add(HammingDistance(descriptor, Descriptor(current_features, candidate)),
               static_cast<int>(candidate), current_features.keypoints[candidate].octave);
    }
    if (!best.Accept(kHammingThresholdHigh, 0.8f)) continue;
    current->map_points[static_cast<std::size_t>(best.best_index)] = point;
    ++matches;
  }
  return matches;
}

namespace {

// The keyframe-to-frame matching of SearchByDescriptors and SearchByBow, which differ only in the
// candidates offered: each keyframe point, offered with its candidate keypoints, keeps its best
// free one (ratio test); each keypoint keeps the best point offered to it (one-to-one); Commit()
// writes the matches into the frame and drops those of inconsistent orientation.
class KeyFrameToFrameMatches {
 public:
  KeyFrameToFrameMatches(const KeyFrame& keyframe, float ratio, Frame* current)
      : keyframe_(keyframe),
        ratio_(ratio),
        current_(current),
        best_distance_(current->size(), 256),
        best_source_(current->size(), -1) {}

  template <typename Indices>
  void Offer(std::size_t j, const Indices& candidates) {
    const auto& point = keyframe_.map_points[j];
    if (point == nullptr || point->bad) return;
    const std::uint8_t* descriptor = Descriptor(*keyframe_.features, j);
    BestTwoMatches best;
    for (const auto i : candidates) {
      if (!IsFree(*current_, i)) continue;
      best.Add(HammingDistance(descriptor, Descriptor(*current_->features, i)), static_cast<int>(i),
               0);
    }
    if (!best.Accept(kHammingThresholdLow, ratio_)) return;
    const auto target = static_cast<std::size_t>(best.best_index);
    if (best.best_distance < best_distance_[target]) {
      best_distance_[target] = best.best_distance;
      best_source_[target] = static_cast<int>(j);
    }
  }

  int Commit() {
    RotationHistogram histogram;
    int matches = 0;
    for (std::size_t i = 0; i < best_source_.size(); ++i) {
      if (best_source_[i] < 0) continue;
      const auto j = static_cast<std::size_t>(best_source_[i]);
      current_->map_points[i] = keyframe_.map_points[j];
      ++matches;
      histogram.Add(keyframe_.features->keypoints[j].angle, current_->features->keypoints[i].angle,
                    static_cast<int>(i));
    }
    RemoveInconsistentRotations(histogram, current_, &matches);
    return matches;
  }

 private:
  const KeyFrame& keyframe_;
  float ratio_;
  Frame* current_;
  std::vector<int> best_distance_;
  std::vector<int> best_source_;
};

}  // namespace

int SearchByDescriptors(const KeyFrame& keyframe, float ratio, Frame* current) {
  std::vector<std::size_t> every_keypoint(current->size());
  std::iota(every_keypoint.begin(), every_keypoint.end(), std::size_t{0});
  KeyFrameToFrameMatches matches(keyframe, ratio, current);
  for (std::size_t j = 0; j < keyframe.map_points.size(); ++j) matches.Offer(j, every_keypoint);
  return matches.Commit();
}

namespace {

// Walks the nodes two direct indices share (both maps are ordered by node id), calling
// visit(indices_a, indices_b) for each.
template <typename Visit>
void ForCommonNodes(const features::FeatureVector& a, const features::FeatureVector& b,
                    Visit visit) {
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->first == ib->first) {
      visit(ia->second, ib->second);
      ++ia;
      ++ib;
    } else if (ia->first < ib->first) {
      ia = a.lower_bound(ib->first);
    } else {
      ib = b.lower_bound(ia->first);
    }
  }
}

bool HasGoodPoint(const KeyFrame& keyframe, std::size_t index) {
  const auto& point = keyframe.map_points[index];
  return point != nullptr && !point->bad;
}

}  // namespace

int SearchByBow(const KeyFrame& keyframe, const features::BagOfWords& frame_bow, float ratio,
                Frame* current) {
  KeyFrameToFrameMatches matches(keyframe, ratio, current);
  ForCommonNodes(keyframe.bow->nodes, frame_bow.nodes,
                 [&](const auto& in_keyframe, const auto& in_frame) {
                   for (const std::uint32_t j : in_keyframe) matches.Offer(j, in_frame);
                 });
  return matches.Commit();
}

int SearchByBow(const KeyFrame& a, const KeyFrame& b, float ratio,
                std::vector<std::shared_ptr<MapPoint>>* matches) {
  const FrameFeatures& fa = *a.features;
  const FrameFeatures& fb = *b.features;
  matches->assign(fa.size(), nullptr);
  // One-to-one: each keypoint of b goes to the keypoint of a it matches best.
  std::vector<int> best_distance_b(fb.size(), 256);
  std::vector<int> best_a_for_b(fb.size(), -1);
  ForCommonNodes(a.bow->nodes, b.bow->nodes, [&](const auto& in_a, const auto& in_b) {
    for (const std::uint32_t i : in_a) {
      if (!HasGoodPoint(a, i)) continue;
      const std::uint8_t* descriptor = Descriptor(fa, i);
      BestTwoMatches best;
      for (const std::uint32_t j : in_b) {
        if (!HasGoodPoint(b, j)) continue;
        best.Add(HammingDistance(descriptor, Descriptor(fb, j)), static_cast<int>(j), 0);
      }
      if (!best.Accept(kHammingThresholdLow, ratio)) continue;
      const auto j = static_cast<std::size_t>(best.best_index);
      if (best.best_distance < best_distance_b[j]) {
        best_distance_b[j] = best.best_distance;
        best_a_for_b[j] = static_cast<int>(i);
      }
    }
  });
  RotationHistogram histogram;
  int count = 0;
  for (std::size_t j = 0; j < fb.size(); ++j) {
    if (best_a_for_b[j] < 0) continue;
    const auto i = static_cast<std::size_t>(best_a_for_b[j]);
    (*matches)[i] = b.map_points[j];
    ++count;
    histogram.Add(fa.keypoints[i].angle, fb.keypoints[j].angle, static_cast<int>(i));
  }
  for (int i : histogram.Inconsistent()) {
    if ((*matches)[static_cast<std::size_t>(i)] != nullptr) {
      (*matches)[static_cast<std::size_t>(i)] = nullptr;
      --count;
    }
  }
  return count;
}

int SearchByProjection(const KeyFrame& keyframe, const Pose& T_cam_world,
                       const std::vector<std::shared_ptr<MapPoint>>& points, double radius_factor,
                       std::vector<std::shared_ptr<MapPoint>>* matches) {
  const FrameCalibration& calibration = *keyframe.calibration;
  const FrameFeatures& features = *keyframe.features;
  std::set<const MapPoint*> already;
  for (const auto& point : *matches) {
    if (point != nullptr) already.insert(point.get());
  }
  const Eigen::Vector3d centre = T_cam_world.inverse().translation();
  std::vector<std::size_t> candidates;
  int added = 0;
  for (const auto& point : points) {
    if (point == nullptr || point->bad || already.count(point.get()) != 0) continue;
    PointProjection projection;
    if (!ProjectIntoView(*point, T_cam_world, centre, calibration, &projection)) continue;
    const double radius =
        radius_factor * calibration.scale_factors[static_cast<std::size_t>(projection.level)];
    features.grid.InArea(static_cast<float>(projection.pixel.x()),
                         static_cast<float>(projection.pixel.y()), static_cast<float>(radius),
                         projection.level - 1, projection.level, &candidates);
    const std::uint8_t* descriptor = point->descriptor.ptr<std::uint8_t>();
    int best_distance = 256;
    int best_index = -1;
    for (std::size_t candidate : candidates) {
      if ((*matches)[candidate] != nullptr) continue;
      const int distance = HammingDistance(descriptor, Descriptor(features, candidate));
      if (distance < best_distance) {
        best_distance = distance;
        best_index = static_cast<int>(candidate);
      }
    }
    if (best_index < 0 || best_distance > kHammingThresholdLow) continue;
    (*matches)[static_cast<std::size_t>(best_index)] = point;
    already.insert(point.get());
    ++added;
  }
  return added;
}

std::vector<std::pair<int, int>> SearchForTriangulation(const KeyFrame& a, const KeyFrame& b) {
  const FrameCalibration& calibration = *a.calibration;
  const Eigen::Matrix3d K = calibration.camera.K();
  // Fundamental matrix F_ba: x_b^T F_ba x_a = 0.
  const Pose T_b_a = b.T_cam_world * a.T_world_cam();
  const Eigen::Vector3d t = T_b_a.translation();
  Eigen::Matrix3d t_cross;
  t_cross << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d K_inv = K.inverse();
  const Eigen::Matrix3d F_ba = K_inv.transpose() * t_cross * T_b_a.rotation() * K_inv;
  // The epipole of a in b: candidates too close to it are ill-conditioned. It is the image of a's
  // centre whether that lies in front of b or behind it; only a sideways motion puts it at
  // infinity.
  const Eigen::Vector3d centre_a_in_b = T_b_a.translation();
  Eigen::Vector2d epipole(-1e9, -1e9);
  if (std::abs(centre_a_in_b.z()) > 1e-9) {
    epipole = calibration.camera.Project(centre_a_in_b);
  }

  const FrameFeatures& fa = *a.features;
  const FrameFeatures& fb = *b.features;
  std::vector<std::size_t> free_b;
  for (std::size_t j = 0; j < fb.size(); ++j) {
    if (b.map_points[j] == nullptr) free_b.push_back(j);
  }
  std::vector<int> best_distance_b(fb.size(), 256);
  std::vector<int> best_a_for_b(fb.size(), -1);
  for (std::size_t i = 0; i < fa.size(); ++i) {
    if (a.map_points[i] != nullptr) continue;
    const Eigen::Vector3d xa(fa.undistorted[i].x(), fa.undistorted[i].y(), 1.0);
    const Eigen::Vector3d line = F_ba * xa;
    const double line_norm2 = line.x() * line.x() + line.y() * line.y();
    if (line_norm2 <= 0.0) continue;
    const std::uint8_t* descriptor = Descriptor(fa, i);
    BestTwoMatches best;
    for (std::size_t j : free_b) {
      const int level_b = fb.keypoints[j].octave;
      const double distance_to_line =
          line.dot(Eigen::Vector3d(fb.undistorted[j].x(), fb.undistorted[j].y(), 1.0));
      if (distance_to_line * distance_to_line / line_norm2 >
          3.84 * calibration.level_sigma2[static_cast<std::size_t>(level_b)]) {
        continue;
      }
      if (!fa.HasDepth(i)) {
        const double ex = epipole.x() - fb.undistorted[j].x();
        const double ey = epipole.y() - fb.undistorted[j].y();
        if (ex * ex + ey * ey <
            100.0 * calibration.scale_factors[static_cast<std::size_t>(level_b)]) {
          continue;
        }
      }
      best.Add(HammingDistance(descriptor, Descriptor(fb, j)), static_cast<int>(j), 0);
    }
    if (!best.Accept(kHammingThresholdLow, 0.6f)) continue;
    const auto j = static_cast<std::size_t>(best.best_index);
    if (best.best_distance < best_distance_b[j]) {
      best_distance_b[j] = best.best_distance;
      best_a_for_b[j] = static_cast<int>(i);
    }
  }
  RotationHistogram histogram;
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t j = 0; j < fb.size(); ++j) {
    if (best_a_for_b[j] < 0) continue;
    histogram.Add(fa.keypoints[static_cast<std::size_t>(best_a_for_b[j])].angle,
                  fb.keypoints[j].angle, static_cast<int>(pairs.size()));
    pairs.emplace_back(best_a_for_b[j], static_cast<int>(j));
  }
  std::vector<bool> rejected(pairs.size(), false);
  for (int index : histogram.Inconsistent()) rejected[static_cast<std::size_t>(index)] = true;
  std::vector<std::pair<int, int>> consistent;
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    if (!rejected[p]) consistent.push_back(pairs[p]);
  }
  return consistent;
}

std::vector<Fusion> FindFusions(const KeyFrame& keyframe, const Pose& T_cam_world,
                                const std::vector<std::shared_ptr<MapPoint>>& points,
                                double radius_factor) {
  const FrameCalibration& calibration = *keyframe.calibration;
  const FrameFeatures& features = *keyframe.features;
  std::vector<Fusion> fusions;
  const Eigen::Vector3d centre = T_cam_world.inverse().translation();
  std::vector<std::size_t> candidates;
  for (const auto& point : points) {
    if (point == nullptr || point->bad ||
        point->observations.count(const_cast<KeyFrame*>(&keyframe)) != 0) {
      continue;
    }
    PointProjection projection;
    if (!ProjectIntoView(*point, T_cam_world, centre, calibration, &projection)) continue;
    const double radius =
        radius_factor * calibration.scale_factors[static_cast<std::size_t>(projection.level)];
    features.grid.InArea(static_cast<float>(projection.pixel.x()),
                         static_cast<float>(projection.pixel.y()), static_cast<float>(radius), -1,
                         -1, &candidates);
    const std::uint8_t* descriptor = point->descriptor.ptr<std::uint8_t>();
    int best_distance = 256;
    int best_index = -1;
    for (std::size_t candidate : candidates) {
      const int level = features.keypoints[candidate].octave;
      if (level < projection.level - 1 || level > projection.level) continue;
      const double inverse_sigma2 =
          calibration.inverse_level_sigma2[static_cast<std::size_t>(level)];
      const double ex = projection.pixel.x() - features.undistorted[candidate].x();
      const double ey = projection.pixel.y() - features.undistorted[candidate].y();
      if (features.HasDepth(candidate)) {
        const double er = projection.u_right - features.u_right[candidate];
        if ((ex * ex + ey * ey + er * er) * inverse_sigma2 > kChi2Rgbd) continue;
      } else if ((ex * ex + ey * ey) * inverse_sigma2 > kChi2Mono) {
        continue;
      }
      const int distance = HammingDistance(descriptor, Descriptor(features, candidate));
      if (distance < best_distance) {
        best_distance = distance;
        best_index = static_cast<int>(candidate);
      }
    }
    if (best_index < 0 || best_distance > kHammingThresholdLow) continue;
    fusions.push_back({point, best_index});
  }
  return fusions;
}

int ApplyFusions(KeyFrame* keyframe, const std::vector<Fusion>& fusions, Map* map,
                 const Map::WriteLock& lock) {
  int fused = 0;
  for (const Fusion& fusion : fusions) {
    const std::shared_ptr<MapPoint>& point = fusion.point;
    // Skipped when something changed since the search (an earlier fusion of this list, or
    // another thread between a read-locked search and this call).
    if (point->bad || point->observations.count(keyframe) != 0) continue;
    const std::shared_ptr<MapPoint> existing =
        keyframe->map_points[static_cast<std::size_t>(fusion.index)];
    if (existing == point) continue;
    if (existing != nullptr && !existing->bad) {
      if (existing->observation_count > point->observation_count) {
        map->Replace(point.get(), existing, lock);
      } else {
        map->Replace(existing.get(), point, lock);
      }
    } else {
      map->AddObservation(point, keyframe, fusion.index, lock);
    }
    ++fused;
  }
  return fused;
}

int Fuse(KeyFrame* keyframe, const std::vector<std::shared_ptr<MapPoint>>& points,
         double radius_factor, Map* map, const Map::WriteLock& lock) {
  return ApplyFusions(
      keyframe, FindFusions(*keyframe, keyframe->T_cam_world, points, radius_factor), map, lock);
}

}  // namespace rgbds::slam

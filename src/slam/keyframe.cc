#include "rgbds/slam/keyframe.h"

#include <algorithm>
#include <memory>
#include <utility>
#include <vector>

namespace rgbds::slam {

KeyFrame::KeyFrame(std::int64_t keyframe_id, const Frame& frame, KeyFrameImages keyframe_images,
                   std::shared_ptr<const features::BagOfWords> bag_of_words)
    : id(keyframe_id),
      frame_id(frame.id),
      frame_index(frame.frame_index),
      timestamp(frame.timestamp),
      calibration(frame.calibration),
      images(std::move(keyframe_images)),
      features(frame.features),
      bow(std::move(bag_of_words)),
      T_cam_world(frame.T_cam_world.value_or(Pose::Identity())),
      map_points(frame.features->size()) {}

void KeyFrame::ReleaseMatchingData() {
  // One empty instance for all: FeatureGrid's default is an empty grid, so searches in it find
  // nothing instead of failing.
  static const auto kNoFeatures = std::make_shared<const FrameFeatures>();
  features = kNoFeatures;
  bow.reset();
  std::vector<std::shared_ptr<MapPoint>>().swap(map_points);
}

int KeyFrame::TrackedMapPoints(int min_observations) const {
  int count = 0;
  for (const auto& point : map_points) {
    if (point == nullptr || point->bad) continue;
    if (min_observations <= 0 || point->observation_count >= min_observations) ++count;
  }
  return count;
}

std::vector<std::shared_ptr<MapPoint>> KeyFrame::ValidMapPoints() const {
  std::vector<std::shared_ptr<MapPoint>> valid;
  valid.reserve(map_points.size());
  for (const auto& point : map_points) {
    if (point != nullptr && !point->bad) valid.push_back(point);
  }
  return valid;
}

std::vector<KeyFrame*> KeyFrame::BestCovisibles(std::size_t n) const {
  const std::size_t count = std::min(n, covisible_by_weight.size());
  return {covisible_by_weight.begin(), covisible_by_weight.begin() + count};
}

double KeyFrame::MedianSceneDepth() const {
  std::vector<double> depths;
  depths.reserve(map_points.size());
  for (const auto& point : map_points) {
    if (point == nullptr || point->bad) continue;
    depths.push_back((T_cam_world * point->p_world).z());
  }
  if (depths.empty()) return 0.0;
  auto middle = depths.begin() + depths.size() / 2;
  std::nth_element(depths.begin(), middle, depths.end());
  return *middle;
}

}  // namespace rgbds::slam

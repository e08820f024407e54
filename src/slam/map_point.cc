#include "rgbds/slam/map_point.h"

#include <algorithm>
#include <cmath>

#include "rgbds/slam/keyframe.h"

namespace rgbds::slam {

bool KeyFrameIdLess::operator()(const KeyFrame* a, const KeyFrame* b) const {
  return a->id < b->id;
}

MapPoint::MapPoint(std::int64_t point_id, const Eigen::Vector3d& position,
                   std::int64_t first_keyframe)
    : id(point_id), first_keyframe_id(first_keyframe), p_world(position) {}

int MapPoint::PredictLevel(double distance, double log_scale_factor, int levels) const {
  if (distance <= 0.0 || max_distance <= 0.0) return 0;
  const int level =
      static_cast<int>(std::ceil(std::log(max_distance / distance) / log_scale_factor));
  return std::clamp(level, 0, levels - 1);
}

}  // namespace rgbds::slam

#pragma once

#include <cstddef>
#include <optional>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/slam/keyframe.h"

namespace rgbds::slam {

// Linear (DLT) triangulation of one point from two normalised image rays (x / z, y / z) seen by
// cameras T_cam_world_a and T_cam_world_b. Empty when the system is degenerate (point at
// infinity).
std::optional<Eigen::Vector3d> TriangulateLinear(const Pose& T_cam_world_a,
                                                 const Eigen::Vector2d& normalised_a,
                                                 const Pose& T_cam_world_b,
                                                 const Eigen::Vector2d& normalised_b);

// ORB-SLAM's choice for an RGB-D match: triangulate when the rays' parallax beats the depth's
// (the parallax a keypoint's depth gives over the virtual stereo baseline), else back-project the
// keypoint whose depth gives the larger parallax. Empty when neither is usable (too little
// parallax and no depth) or the point lands behind either camera. The caller holds the map's
// read lock (keyframe poses).
std::optional<Eigen::Vector3d> TriangulateRgbdPair(const KeyFrame& a, std::size_t index_a,
                                                   const KeyFrame& b, std::size_t index_b,
                                                   double baseline);

}  // namespace rgbds::slam

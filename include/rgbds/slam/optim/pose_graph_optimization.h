#pragma once

#include <vector>

#include "rgbds/core/pose.h"

namespace rgbds::slam {

// A relative-pose constraint of the essential graph between vertices `from` and `to`:
// the measured T_from_to = T_cam_from_world * T_cam_to_world^-1 (the `to` camera in the `from`
// camera's frame), taken from the keyframe poses before the correction (spanning tree,
// covisibility edges) or from the loop's registration (loop edges).
struct PoseGraphEdge {
  int from = 0;
  int to = 0;
  Pose T_from_to = Pose::Identity();
  double weight = 1.0;  // scales the 6-vector residual (information = weight^2 * identity)
};

struct PoseGraphOptions {
  int max_iterations = 20;  // Levenberg-Marquardt iterations (ORB-SLAM: 20)
  // Translation residuals are multiplied by this (metres -> comparable to radians); 1 = ORB-SLAM.
  double translation_weight = 1.0;
  int threads = 1;
  void Check() const;  // throws rgbds::Error naming the field out of range
};

struct PoseGraphResult {
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
};

// Essential-graph optimisation in SE(3) (RGB-D: no scale drift), with Ceres: minimises
// sum_e weight_e^2 |Log(T_from_to_e^-1 * T_from * T_to^-1)|^2 over the poses T_cam_world of the
// vertices that are not `fixed` (at least one should be). `T_cam_world` is updated in place.
// Throws rgbds::Error for an edge naming a vertex out of range, sizes that differ, or non-finite
// input. Thread-safe (no shared state).
PoseGraphResult OptimizePoseGraph(const std::vector<PoseGraphEdge>& edges,
                                  const std::vector<bool>& fixed, std::vector<Pose>* T_cam_world,
                                  const PoseGraphOptions& options = {});

}  // namespace rgbds::slam

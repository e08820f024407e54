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
  int threads = 1;     // for Ceres's evaluation of the residuals and Jacobians
  void Check() const;  // throws rgbds::Error naming the field out of range
};

struct PoseGraphResult {
  int iterations = 0;  // Levenberg-Marquardt steps taken (accepted and rejected)
  // 0.5 * sum of squared residuals (Ceres's convention), before and after.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool converged = false;  // a Ceres tolerance was met before max_iterations (or nothing to solve)
};

// Essential-graph optimisation in SE(3) (RGB-D: no scale drift), with Ceres: minimises
// sum_e weight_e^2 (|Log(R_E)|^2 + translation_weight^2 |t_E|^2), E = T_from_to_e^-1 * T_from *
// T_to^-1, over the poses T_cam_world of the vertices that are not `fixed` (at least one should
// be, or the solution is only defined up to a rigid motion). Levenberg-Marquardt with analytic
// Jacobians and a sparse Cholesky of the normal equations (Eigen's, single-threaded). `T_cam_world`
// is updated in place; fixed vertices and vertices no edge names are left untouched. With every
// vertex of every edge fixed it returns at once. Throws rgbds::Error for an edge naming a vertex
// out of range or connecting a vertex to itself, a non-positive weight, sizes that differ,
// non-finite or non-rigid poses, or bad options. Thread-safe (no shared state).
PoseGraphResult OptimizePoseGraph(const std::vector<PoseGraphEdge>& edges,
                                  const std::vector<bool>& fixed, std::vector<Pose>* T_cam_world,
                                  const PoseGraphOptions& options = {});

}  // namespace rgbds::slam

#include "rgbds/slam/optim/pose_graph_optimization.h"

#include <cmath>

#include <ceres/problem.h>
#include <ceres/solver.h>
#include <ceres/types.h>

#include "pose_parameterization.h"
#include "relative_pose_cost.h"
#include "rgbds/core/error.h"

namespace rgbds::slam {
namespace {

void CheckInput(const std::vector<PoseGraphEdge>& edges, const std::vector<bool>& fixed,
                const std::vector<Pose>& T_cam_world) {
  const int num_vertices = static_cast<int>(T_cam_world.size());
  RGBDS_CHECK(fixed.size() == T_cam_world.size(),
              "pose graph: {} fixed flags for {} poses, expected one per pose", fixed.size(),
              T_cam_world.size());
  for (int i = 0; i < num_vertices; ++i) {
    RGBDS_CHECK(IsValidRigidTransform(T_cam_world[i].matrix()),
                "pose graph: vertex {} has a non-finite or non-rigid T_cam_world", i);
  }
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const PoseGraphEdge& edge = edges[e];
    RGBDS_CHECK(edge.from >= 0 && edge.from < num_vertices,
                "pose graph: edge {} starts at vertex {}, expected [0, {})", e, edge.from,
                num_vertices);
    RGBDS_CHECK(edge.to >= 0 && edge.to < num_vertices,
                "pose graph: edge {} ends at vertex {}, expected [0, {})", e, edge.to,
                num_vertices);
    RGBDS_CHECK(edge.from != edge.to, "pose graph: edge {} connects vertex {} to itself", e,
                edge.from);
    RGBDS_CHECK(IsValidRigidTransform(edge.T_from_to.matrix()),
                "pose graph: edge {} ({} -> {}) has a non-finite or non-rigid T_from_to", e,
                edge.from, edge.to);
    RGBDS_CHECK(std::isfinite(edge.weight) && edge.weight > 0.0,
                "pose graph: edge {} ({} -> {}) has weight {}, expected finite and > 0", e,
                edge.from, edge.to, edge.weight);
  }
}

// The normal equations of an essential graph are block-sparse (a 6x6 block per vertex and per
// edge) with nothing worth eliminating first, unlike bundle adjustment's points. Measured on the
// benchmark's loops of 100 to 1600 vertices (process CPU time): a sparse Cholesky of them beats
// SPARSE_SCHUR by 1.6 to 2.5x; Eigen's simplicial LDLT beats SuiteSparse's CHOLMOD by 1.5 to 1.8x
// (CHOLMOD's supernodal factorisation also starts OpenMP threads, which would compete with
// tracking and local mapping) and is within 10 % of CXSparse (gone from Ceres 2.2). A dense
// Cholesky is 35x slower at 100 vertices.
void SetLinearSolver(ceres::Solver::Options* solver_options) {
  solver_options->linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    solver_options->sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    solver_options->sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else {
    // A Ceres built without any sparse library: correct, but only usable for small graphs.
    solver_options->linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  }
}

}  // namespace

void PoseGraphOptions::Check() const {
  RGBDS_CHECK(max_iterations >= 1, "pose graph: max_iterations is {}, expected at least 1",
              max_iterations);
  RGBDS_CHECK(std::isfinite(translation_weight) && translation_weight > 0.0,
              "pose graph: translation_weight is {}, expected finite and > 0", translation_weight);
  RGBDS_CHECK(threads >= 1, "pose graph: threads is {}, expected at least 1", threads);
}

PoseGraphResult OptimizePoseGraph(const std::vector<PoseGraphEdge>& edges,
                                  const std::vector<bool>& fixed, std::vector<Pose>* T_cam_world,
                                  const PoseGraphOptions& options) {
  RGBDS_CHECK(T_cam_world != nullptr, "pose graph: T_cam_world must not be null");
  options.Check();
  CheckInput(edges, fixed, *T_cam_world);

  const int num_vertices = static_cast<int>(T_cam_world->size());
  std::vector<PoseParameters> poses(num_vertices);
  for (int i = 0; i < num_vertices; ++i) poses[i] = ToPoseParameters((*T_cam_world)[i]);

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  PoseManifold manifold;
  std::vector<bool> added(num_vertices, false);
  std::vector<bool> optimised(num_vertices, false);
  const auto add_vertex = [&](int vertex) {
    if (added[vertex]) return;
    added[vertex] = true;
    double* block = poses[vertex].data();
    if (fixed[vertex]) {
      problem.AddParameterBlock(block, kPoseParameterSize);
      problem.SetParameterBlockConstant(block);
    } else {
      problem.AddParameterBlock(block, kPoseParameterSize, &manifold);
      optimised[vertex] = true;
    }
  };
  bool any_free_vertex = false;
  for (const PoseGraphEdge& edge : edges) {
    add_vertex(edge.from);
    add_vertex(edge.to);
    any_free_vertex |= !fixed[edge.from] || !fixed[edge.to];
    problem.AddResidualBlock(
        new RelativePoseCost(edge.T_from_to, edge.weight, options.translation_weight), nullptr,
        poses[edge.from].data(), poses[edge.to].data());
  }

  PoseGraphResult result;
  if (!any_free_vertex) {
    // Nothing to solve for: report the cost of the poses as they are.
    if (!edges.empty()) {
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &result.initial_cost, nullptr, nullptr,
                       nullptr);
    }
    result.final_cost = result.initial_cost;
    result.converged = true;
    return result;
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  SetLinearSolver(&solver_options);
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.threads;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  for (int i = 0; i < num_vertices; ++i) {
    if (optimised[i]) (*T_cam_world)[i] = FromPoseParameters(poses[i]);
  }
  result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  return result;
}

}  // namespace rgbds::slam

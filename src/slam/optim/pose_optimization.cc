#include "rgbds/slam/optim/pose_optimization.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "cost_functions.h"
#include "dense_depth_cost.h"
#include "pose_parameterization.h"
#include "rgbds/core/error.h"

namespace rgbds::slam {
namespace {

void CheckObservation(const PoseObservation& observation, std::size_t index) {
  RGBDS_CHECK(observation.p_world.allFinite(),
              "pose optimisation: observation {} has a non-finite map point ({}, {}, {})", index,
              observation.p_world.x(), observation.p_world.y(), observation.p_world.z());
  RGBDS_CHECK(observation.pixel.allFinite() &&
                  (!observation.u_right || std::isfinite(*observation.u_right)),
              "pose optimisation: observation {} has a non-finite keypoint ({}, {}, u_right {})",
              index, observation.pixel.x(), observation.pixel.y(),
              observation.u_right.value_or(-1.0));
  RGBDS_CHECK(std::isfinite(observation.information) && observation.information > 0.0,
              "pose optimisation: observation {} has information {}, expected finite and > 0",
              index, observation.information);
  RGBDS_CHECK(
      std::isfinite(observation.disparity_information) && observation.disparity_information >= 0.0,
      "pose optimisation: observation {} has disparity information {}, expected finite "
      "and >= 0",
      index, observation.disparity_information);
}

ceres::Solver::Options MakeSolverOptions(int iterations) {
  ceres::Solver::Options solver_options;
  // 6 unknowns: the normal equations are a 6x6 matrix, cheaper than a QR of the whole Jacobian.
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = iterations;
  solver_options.num_threads = 1;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.logging_type = ceres::SILENT;
  return solver_options;
}

// The robust spread (1.4826 median |e|) of the normalised disparity residuals e of the
// observations whose (u, v) part fits at `pose`, in units of the sensor model's sigma (`scale`
// is the one the costs were built with); nullopt with fewer than 10 such observations.
std::optional<double> DisparitySpread(
    const std::vector<std::unique_ptr<ceres::CostFunction>>& costs,
    const std::vector<PoseObservation>& observations, double scale, double* const* pose) {
  constexpr double kChi2TwoDof = 5.991;
  constexpr std::size_t kMinSamples = 10;
  std::vector<double> magnitudes;
  magnitudes.reserve(costs.size());
  for (std::size_t i = 0; i < costs.size(); ++i) {
    if (observations[i].disparity_information <= 0.0 || costs[i]->num_residuals() != 3) continue;
    double residuals[3];
    if (!costs[i]->Evaluate(pose, residuals, nullptr)) continue;
    if (residuals[0] * residuals[0] + residuals[1] * residuals[1] > kChi2TwoDof) continue;
    magnitudes.push_back(std::abs(residuals[2]) * scale);
  }
  if (magnitudes.size() < kMinSamples) return std::nullopt;
  const auto middle = magnitudes.begin() + static_cast<std::ptrdiff_t>(magnitudes.size() / 2);
  std::nth_element(magnitudes.begin(), middle, magnitudes.end());
  return 1.4826 * *middle;
}

}  // namespace

void PoseOptimizationOptions::Check() const {
  RGBDS_CHECK(rounds >= 1, "pose optimisation: rounds is {}, expected at least 1", rounds);
  RGBDS_CHECK(iterations_per_round >= 1,
              "pose optimisation: iterations_per_round is {}, expected at least 1",
              iterations_per_round);
  RGBDS_CHECK(std::isfinite(huber_mono) && huber_mono > 0.0,
              "pose optimisation: huber_mono is {}, expected finite and > 0", huber_mono);
  RGBDS_CHECK(std::isfinite(huber_rgbd) && huber_rgbd > 0.0,
              "pose optimisation: huber_rgbd is {}, expected finite and > 0", huber_rgbd);
}

PoseOptimizationResult OptimizePose(const RgbdIntrinsics& intrinsics,
                                    std::vector<PoseObservation>* observations, Pose* T_cam_world,
                                    const PoseOptimizationOptions& options,
                                    const DenseDepthTerm* dense) {
  RGBDS_CHECK(observations != nullptr && T_cam_world != nullptr,
              "pose optimisation: observations and T_cam_world must not be null");
  options.Check();
  intrinsics.Check();
  RGBDS_CHECK(T_cam_world->matrix().allFinite(),
              "pose optimisation: the initial T_cam_world has non-finite entries");
  for (std::size_t i = 0; i < observations->size(); ++i) CheckObservation((*observations)[i], i);
  if (dense != nullptr) dense->options.Check();

  PoseOptimizationResult result;
  const int num_observations = static_cast<int>(observations->size());
  if (num_observations < 3) {
    for (PoseObservation& observation : *observations) observation.outlier = true;
    result.outliers = num_observations;
    return result;
  }

  // The functors are built once and shared by every round's problem (which does not own them).
  // `depth_scale` scales the depth sigmas of the depth-weighted ones (adaptive_depth_noise).
  std::vector<std::unique_ptr<ceres::CostFunction>> costs(observations->size());
  double depth_scale = 1.0;
  const auto build_costs = [&](bool only_depth_weighted) {
    for (std::size_t i = 0; i < observations->size(); ++i) {
      const PoseObservation& observation = (*observations)[i];
      if (only_depth_weighted && observation.disparity_information <= 0.0) continue;
      costs[i] = MakePoseOnlyCost(intrinsics, observation.p_world, observation.pixel,
                                  observation.u_right, observation.information,
                                  observation.disparity_information / (depth_scale * depth_scale));
    }
  };
  build_costs(false);
  bool depth_weighted = false;
  for (const PoseObservation& observation : *observations) {
    depth_weighted = depth_weighted || observation.disparity_information > 0.0;
  }
  ceres::HuberLoss huber_mono(options.huber_mono);
  ceres::HuberLoss huber_rgbd(options.huber_rgbd);
  PoseManifold manifold;
  PoseParameters pose = ToPoseParameters(*T_cam_world);
  double* const pose_block = pose.data();

  // Observations in front of the camera whose chi-square is under the threshold at the current
  // pose are inliers; the rest (also those that fail to project) are outliers.
  const auto classify = [&]() {
    for (int i = 0; i < num_observations; ++i) {
      PoseObservation& observation = (*observations)[i];
      const double chi2 = ChiSquare(*costs[i], &pose_block);
      observation.outlier = !(chi2 <= ChiSquareThreshold(*costs[i])) ||
                            DepthInCamera(pose_block, observation.p_world) <= 0.0;
    }
  };

  // Points behind the camera cannot be part of the first round any more than of later ones.
  for (PoseObservation& observation : *observations) {
    if (DepthInCamera(pose_block, observation.p_world) <= 0.0) observation.outlier = true;
  }

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  const ceres::Solver::Options solver_options = MakeSolverOptions(options.iterations_per_round);
  bool solved = false;
  for (int round = 0; round < options.rounds; ++round) {
    // The depth sigmas of this round: the spread at the pose it starts from (the outlier flags
    // follow the new costs).
    if (options.adaptive_depth_noise && depth_weighted) {
      const std::optional<double> spread =
          DisparitySpread(costs, *observations, depth_scale, &pose_block);
      const double scale = spread ? std::max(1.0, *spread) : depth_scale;
      if (std::abs(scale - depth_scale) > 0.01 * depth_scale) {
        depth_scale = scale;
        build_costs(true);
        if (round > 0) classify();
      }
    }
    // A fresh problem per round over the preallocated functors: building it costs about 25 us for
    // 500 observations (some 10 % of a round's solve, measured), and it spares the bookkeeping of
    // removing and re-adding residual blocks between rounds.
    ceres::Problem problem(problem_options);
    problem.AddParameterBlock(pose_block, kPoseParameterSize, &manifold);
    const bool robust = round + 1 < options.rounds;
    int included = 0;
    for (int i = 0; i < num_observations; ++i) {
      if ((*observations)[i].outlier) continue;
      ceres::LossFunction* loss = nullptr;
      if (robust) loss = costs[i]->num_residuals() == 2 ? &huber_mono : &huber_rgbd;
      problem.AddResidualBlock(costs[i].get(), loss, pose_block);
      ++included;
    }
    // Too few inliers constrain 6 unknowns poorly: keep the pose reached so far.
    if (included < 3) break;
    // The dense term, associated afresh at the pose this round starts from (its robust weights
    // are fixed for the round: iteratively reweighted least squares).
    std::unique_ptr<DensePointToPlaneCost> dense_cost;
    if (dense != nullptr) {
      std::vector<DenseCorrespondence> correspondences =
          AssociateDense(*dense, FromPoseParameters(pose));
      result.dense_correspondences = static_cast<int>(correspondences.size());
      if (result.dense_correspondences >= dense->options.min_correspondences) {
        dense_cost = std::make_unique<DensePointToPlaneCost>(std::move(correspondences));
        problem.AddResidualBlock(dense_cost.get(), nullptr, pose_block);
      } else {
        result.dense_correspondences = 0;
      }
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    classify();
    solved = true;
  }
  if (solved) {
    *T_cam_world = FromPoseParameters(pose);
  } else {
    classify();  // the flags must describe the (unchanged) pose, not the caller's guess
  }
  result.depth_noise_scale = depth_scale;
  for (const PoseObservation& observation : *observations) {
    if (observation.outlier) {
      ++result.outliers;
    } else {
      ++result.inliers;
    }
  }
  return result;
}

}  // namespace rgbds::slam

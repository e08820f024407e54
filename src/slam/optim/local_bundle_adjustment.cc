#include "rgbds/slam/optim/local_bundle_adjustment.h"

#include <cmath>
#include <memory>

#include <ceres/iteration_callback.h>
#include <ceres/loss_function.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "cost_functions.h"
#include "pose_parameterization.h"
#include "rgbds/core/error.h"

namespace rgbds::slam {
namespace {

void CheckProblem(const BundleProblem& problem) {
  const int num_keyframes = static_cast<int>(problem.keyframes.size());
  const int num_points = static_cast<int>(problem.points.size());
  for (int i = 0; i < num_keyframes; ++i) {
    RGBDS_CHECK(problem.keyframes[i].T_cam_world.matrix().allFinite(),
                "bundle adjustment: keyframe {} (id {}) has a non-finite T_cam_world", i,
                problem.keyframes[i].id);
  }
  for (int i = 0; i < num_points; ++i) {
    const Eigen::Vector3d& p_world = problem.points[i].p_world;
    RGBDS_CHECK(p_world.allFinite(), "bundle adjustment: point {} (id {}) is ({}, {}, {})", i,
                problem.points[i].id, p_world.x(), p_world.y(), p_world.z());
  }
  for (std::size_t i = 0; i < problem.observations.size(); ++i) {
    const BundleObservation& observation = problem.observations[i];
    RGBDS_CHECK(observation.keyframe >= 0 && observation.keyframe < num_keyframes,
                "bundle adjustment: observation {} refers to keyframe {}, expected [0, {})", i,
                observation.keyframe, num_keyframes);
    RGBDS_CHECK(observation.point >= 0 && observation.point < num_points,
                "bundle adjustment: observation {} refers to point {}, expected [0, {})", i,
                observation.point, num_points);
    RGBDS_CHECK(observation.pixel.allFinite() &&
                    (!observation.u_right || std::isfinite(*observation.u_right)),
                "bundle adjustment: observation {} has a non-finite keypoint ({}, {}, u_right {})",
                i, observation.pixel.x(), observation.pixel.y(),
                observation.u_right.value_or(-1.0));
    RGBDS_CHECK(std::isfinite(observation.information) && observation.information > 0.0,
                "bundle adjustment: observation {} has information {}, expected finite and > 0", i,
                observation.information);
    RGBDS_CHECK(std::isfinite(observation.disparity_information) &&
                    observation.disparity_information >= 0.0,
                "bundle adjustment: observation {} has disparity information {}, expected finite "
                "and >= 0",
                i, observation.disparity_information);
  }
}

// Above this many free keyframes the Schur complement is solved with sparse Cholesky. Measured
// on co-visible synthetic windows: dense is faster at 10, 20 and 60 free keyframes (50, 190 and
// 1200 ms against 54, 255 and 1700 ms); sparse should only pay off on windows much larger than
// ORB-SLAM's, whose keyframes do not all share points.
constexpr int kMaxDenseSchurKeyframes = 100;

// Stops the solve, keeping the estimate reached so far, once the caller raises the flag.
class AbortCallback final : public ceres::IterationCallback {
 public:
  explicit AbortCallback(const std::atomic<bool>* abort) : abort_(abort) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (abort_ != nullptr && abort_->load(std::memory_order_relaxed)) {
      aborted_ = true;
      // Not SOLVER_ABORT: that one discards the iterations done so far.
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }

  bool aborted() const { return aborted_; }

 private:
  const std::atomic<bool>* abort_;
  bool aborted_ = false;
};

// The working copy of the problem: parameter blocks, one cost per observation and which
// observations take part in the next solve.
class BundleSolver {
 public:
  BundleSolver(const RgbdIntrinsics& intrinsics, const BundleProblem& problem,
               const BundleAdjustmentOptions& options)
      : problem_(problem),
        options_(options),
        huber_mono_(options.huber_mono),
        huber_rgbd_(options.huber_rgbd),
        abort_callback_(options.abort) {
    poses_.reserve(problem.keyframes.size());
    for (const BundleKeyFrame& keyframe : problem.keyframes) {
      poses_.push_back(ToPoseParameters(keyframe.T_cam_world));
    }
    points_.reserve(problem.points.size());
    for (const BundlePoint& point : problem.points) points_.push_back(point.p_world);
    costs_.reserve(problem.observations.size());
    for (const BundleObservation& observation : problem.observations) {
      costs_.push_back(MakeBundleCost(intrinsics, observation.pixel, observation.u_right,
                                      observation.information, observation.disparity_information));
    }
    included_.assign(problem.observations.size(), true);
  }

  double ChiSquareOf(int observation) const {
    const BundleObservation& edge = problem_.observations[observation];
    const double* parameters[2] = {poses_[edge.keyframe].data(), points_[edge.point].data()};
    return ChiSquare(*costs_[observation], parameters);
  }

  bool IsOutlier(int observation) const {
    const BundleObservation& edge = problem_.observations[observation];
    return !(ChiSquareOf(observation) <= ChiSquareThreshold(*costs_[observation])) ||
           DepthInCamera(poses_[edge.keyframe].data(), points_[edge.point]) <= 0.0;
  }

  // 0.5 * sum of Huber-robustified chi-squares over every observation, whether it takes part in
  // the solve or not, so that the costs before and after are comparable.
  double RobustCost() const {
    double cost = 0.0;
    for (int i = 0; i < NumObservations(); ++i) {
      cost += 0.5 * HuberOfChiSquare(ChiSquareOf(i), HuberDelta(i));
    }
    return cost;
  }

  // Leaves out of the next solve the observations above the threshold or behind the camera.
  void ExcludeOutliers() {
    for (int i = 0; i < NumObservations(); ++i) included_[i] = !IsOutlier(i);
  }

  void ExcludeBehindCamera() {
    for (int i = 0; i < NumObservations(); ++i) {
      const BundleObservation& edge = problem_.observations[i];
      if (DepthInCamera(poses_[edge.keyframe].data(), points_[edge.point]) <= 0.0) {
        included_[i] = false;
      }
    }
  }

  // Runs `iterations` Levenberg-Marquardt iterations over the included observations (Huber loss
  // on each); returns false when the caller's abort flag stopped it.
  bool Solve(int iterations) {
    if (iterations <= 0) return true;
    if (AbortRequested()) return false;
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    std::vector<bool> pose_added(poses_.size(), false);
    std::vector<bool> point_added(points_.size(), false);
    bool any_free_block = false;
    int num_free_keyframes = 0;
    for (int i = 0; i < NumObservations(); ++i) {
      if (!included_[i]) continue;
      const BundleObservation& edge = problem_.observations[i];
      double* pose = poses_[edge.keyframe].data();
      double* point = points_[edge.point].data();
      if (!pose_added[edge.keyframe]) {
        pose_added[edge.keyframe] = true;
        if (problem_.keyframes[edge.keyframe].fixed) {
          problem.AddParameterBlock(pose, kPoseParameterSize);
          problem.SetParameterBlockConstant(pose);
        } else {
          problem.AddParameterBlock(pose, kPoseParameterSize, &manifold_);
          any_free_block = true;
          ++num_free_keyframes;
        }
        // Points are eliminated first (group 0): the Schur complement leaves the poses.
        ordering->AddElementToGroup(pose, 1);
      }
      if (!point_added[edge.point]) {
        point_added[edge.point] = true;
        problem.AddParameterBlock(point, 3);
        ordering->AddElementToGroup(point, 0);
        any_free_block = true;
      }
      problem.AddResidualBlock(costs_[i].get(), Loss(i), pose, point);
    }
    if (!any_free_block) return true;

    ceres::Solver::Options solver_options;
    solver_options.max_num_iterations = iterations;
    solver_options.num_threads = options_.threads;
    solver_options.minimizer_progress_to_stdout = false;
    solver_options.logging_type = ceres::SILENT;
    // The reduced camera matrix of a local window (6 x free keyframes, nearly dense since the
    // window's keyframes share points) is small: a dense Cholesky beats SuiteSparse's symbolic
    // analysis and factorisation there.
    if (num_free_keyframes > kMaxDenseSchurKeyframes &&
        ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
      solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
      solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    } else {
      solver_options.linear_solver_type = ceres::DENSE_SCHUR;
    }
    solver_options.linear_solver_ordering = ordering;
    solver_options.callbacks.push_back(&abort_callback_);
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    return !abort_callback_.aborted();
  }

  // Writes the estimate and the final outlier flags back; returns the number of outliers.
  int WriteBack(BundleProblem* problem) const {
    for (std::size_t i = 0; i < poses_.size(); ++i) {
      if (!problem->keyframes[i].fixed) {
        problem->keyframes[i].T_cam_world = FromPoseParameters(poses_[i]);
      }
    }
    for (std::size_t i = 0; i < points_.size(); ++i) problem->points[i].p_world = points_[i];
    int outliers = 0;
    for (int i = 0; i < NumObservations(); ++i) {
      problem->observations[i].outlier = IsOutlier(i);
      if (problem->observations[i].outlier) ++outliers;
    }
    return outliers;
  }

  bool AbortRequested() const {
    return options_.abort != nullptr && options_.abort->load(std::memory_order_relaxed);
  }

 private:
  int NumObservations() const { return static_cast<int>(costs_.size()); }

  bool IsMono(int observation) const { return costs_[observation]->num_residuals() == 2; }

  double HuberDelta(int observation) const {
    return IsMono(observation) ? options_.huber_mono : options_.huber_rgbd;
  }

  ceres::LossFunction* Loss(int observation) {
    return IsMono(observation) ? static_cast<ceres::LossFunction*>(&huber_mono_) : &huber_rgbd_;
  }

  const BundleProblem& problem_;
  const BundleAdjustmentOptions& options_;
  std::vector<PoseParameters> poses_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs_;
  std::vector<bool> included_;
  ceres::HuberLoss huber_mono_;
  ceres::HuberLoss huber_rgbd_;
  PoseManifold manifold_;
  AbortCallback abort_callback_;
};

}  // namespace

void BundleAdjustmentOptions::Check() const {
  RGBDS_CHECK(first_iterations >= 0, "bundle adjustment: first_iterations is {}, expected >= 0",
              first_iterations);
  RGBDS_CHECK(second_iterations >= 0, "bundle adjustment: second_iterations is {}, expected >= 0",
              second_iterations);
  RGBDS_CHECK(std::isfinite(huber_mono) && huber_mono > 0.0,
              "bundle adjustment: huber_mono is {}, expected finite and > 0", huber_mono);
  RGBDS_CHECK(std::isfinite(huber_rgbd) && huber_rgbd > 0.0,
              "bundle adjustment: huber_rgbd is {}, expected finite and > 0", huber_rgbd);
  RGBDS_CHECK(threads >= 1, "bundle adjustment: threads is {}, expected at least 1", threads);
}

BundleAdjustmentResult LocalBundleAdjustment(const RgbdIntrinsics& intrinsics,
                                             BundleProblem* problem,
                                             const BundleAdjustmentOptions& options) {
  RGBDS_CHECK(problem != nullptr, "bundle adjustment: the problem must not be null");
  options.Check();
  intrinsics.Check();
  CheckProblem(*problem);

  BundleAdjustmentResult result;
  bool any_free_keyframe = false;
  for (const BundleKeyFrame& keyframe : problem->keyframes) any_free_keyframe |= !keyframe.fixed;
  if (!any_free_keyframe && problem->points.empty()) return result;

  BundleSolver solver(intrinsics, *problem, options);
  result.initial_cost = solver.RobustCost();
  // ORB-SLAM's two passes. The second keeps the Huber loss: every observation left in it starts
  // under the chi-square threshold, where the Huber loss (delta = sqrt(threshold)) is quadratic,
  // so it only matters for those that drift out during the pass.
  solver.ExcludeBehindCamera();
  bool finished = solver.Solve(options.first_iterations);
  if (finished) {
    solver.ExcludeOutliers();
    finished = solver.Solve(options.second_iterations);
  }
  result.aborted = !finished;
  result.outliers = solver.WriteBack(problem);
  result.final_cost = solver.RobustCost();
  return result;
}

}  // namespace rgbds::slam

#include "rgbds/slam/optim/local_bundle_adjustment.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

using testing::LookAtOrigin;
using testing::TestIntrinsics;

struct SyntheticBundle {
  BundleProblem truth;
  BundleProblem perturbed;
  std::vector<bool> gross_outlier;  // per observation
};

// `num_keyframes` cameras on a 3 m circle around a 2 m cube of `num_points` points, the first
// `num_fixed` held fixed. Observations: 1-pixel noise, 70 % with depth, `outlier_ratio` of them
// moved 20 to 100 pixels. Free keyframes are perturbed by 5 cm and 2 degrees, points by 5 cm.
SyntheticBundle MakeSyntheticBundle(int num_keyframes, int num_fixed, int num_points,
                                    double outlier_ratio, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const RgbdIntrinsics intrinsics = TestIntrinsics();
  SyntheticBundle bundle;
  for (int k = 0; k < num_keyframes; ++k) {
    const double angle = 2.0 * kPi * k / num_keyframes;
    BundleKeyFrame keyframe;
    keyframe.id = 100 + k;
    keyframe.T_cam_world = LookAtOrigin(
        Eigen::Vector3d(3.0 * std::cos(angle), 0.3 * std::sin(3.0 * angle), 3.0 * std::sin(angle)));
    keyframe.fixed = k < num_fixed;
    bundle.truth.keyframes.push_back(keyframe);
  }
  for (int i = 0; i < num_points; ++i) {
    BundlePoint point;
    point.id = 1000 + i;
    point.p_world =
        Eigen::Vector3d(unit(random), unit(random), unit(random)) * 2.0 - Eigen::Vector3d::Ones();
    bundle.truth.points.push_back(point);
  }
  for (int k = 0; k < num_keyframes; ++k) {
    for (int i = 0; i < num_points; ++i) {
      const Eigen::Vector3d p_cam =
          bundle.truth.keyframes[k].T_cam_world * bundle.truth.points[i].p_world;
      const Eigen::Vector3d projection = testing::Project(intrinsics, p_cam);
      if (p_cam.z() < 0.3 || !testing::InImage(projection)) continue;
      BundleObservation observation;
      observation.keyframe = k;
      observation.point = i;
      Eigen::Vector3d measured =
          projection + Eigen::Vector3d(normal(random), normal(random), normal(random));
      const bool gross = unit(random) < outlier_ratio;
      if (gross) {
        const double direction = 2.0 * kPi * unit(random);
        const double distance = 20.0 + 80.0 * unit(random);
        measured.x() += distance * std::cos(direction);
        measured.y() += distance * std::sin(direction);
        measured.z() += distance * std::cos(direction);
      }
      observation.pixel = measured.head<2>();
      observation.u_right = unit(random) < 0.7 ? std::optional<double>(measured.z()) : std::nullopt;
      bundle.truth.observations.push_back(observation);
      bundle.gross_outlier.push_back(gross);
    }
  }
  bundle.perturbed = bundle.truth;
  for (BundleKeyFrame& keyframe : bundle.perturbed.keyframes) {
    if (!keyframe.fixed) {
      keyframe.T_cam_world =
          testing::Perturb(keyframe.T_cam_world, 0.05, 2.0 * kPi / 180.0, random);
    }
  }
  for (BundlePoint& point : bundle.perturbed.points) {
    point.p_world +=
        0.05 * Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  }
  return bundle;
}

double MeanKeyframeError(const BundleProblem& estimate, const BundleProblem& truth) {
  double sum = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < truth.keyframes.size(); ++k) {
    if (truth.keyframes[k].fixed) continue;
    sum += testing::CentreError(estimate.keyframes[k].T_cam_world, truth.keyframes[k].T_cam_world);
    ++count;
  }
  return sum / count;
}

double RmsPointError(const BundleProblem& estimate, const BundleProblem& truth) {
  double sum = 0.0;
  for (std::size_t i = 0; i < truth.points.size(); ++i) {
    sum += (estimate.points[i].p_world - truth.points[i].p_world).squaredNorm();
  }
  return std::sqrt(sum / truth.points.size());
}

TEST(LocalBundleAdjustment, ConvergesToTheTruthAndFlagsOutliers) {
  SyntheticBundle bundle = MakeSyntheticBundle(8, 2, 400, 0.03, 21);
  ASSERT_GT(bundle.truth.observations.size(), 1500u);
  BundleProblem problem = bundle.perturbed;
  const double initial_keyframe_error = MeanKeyframeError(problem, bundle.truth);
  const double initial_point_error = RmsPointError(problem, bundle.truth);

  const BundleAdjustmentResult result = LocalBundleAdjustment(TestIntrinsics(), &problem);

  // What the noise allows: the same solve started from the truth.
  BundleProblem from_truth = bundle.truth;
  const BundleAdjustmentResult floor = LocalBundleAdjustment(TestIntrinsics(), &from_truth);

  EXPECT_FALSE(result.aborted);
  // The gross outliers keep a Huber cost of their own; the rest falls to the noise floor.
  EXPECT_LT(result.final_cost, 0.2 * result.initial_cost)
      << result.initial_cost << " -> " << result.final_cost;
  EXPECT_LT(result.final_cost, 1.01 * floor.final_cost);
  const double final_keyframe_error = MeanKeyframeError(problem, bundle.truth);
  const double final_point_error = RmsPointError(problem, bundle.truth);
  EXPECT_LT(final_keyframe_error, 0.1 * initial_keyframe_error)
      << initial_keyframe_error << " -> " << final_keyframe_error;
  EXPECT_LT(final_point_error, 0.2 * initial_point_error)
      << initial_point_error << " -> " << final_point_error;
  EXPECT_LT(final_keyframe_error, 1.2 * MeanKeyframeError(from_truth, bundle.truth) + 1e-4);
  EXPECT_LT(final_point_error, 1.2 * RmsPointError(from_truth, bundle.truth) + 1e-4);

  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(problem.keyframes[k].T_cam_world.matrix(),
              bundle.perturbed.keyframes[k].T_cam_world.matrix());
  }
  for (std::size_t k = 0; k < problem.keyframes.size(); ++k) {
    EXPECT_EQ(problem.keyframes[k].id, bundle.truth.keyframes[k].id);
  }

  int gross = 0, gross_flagged = 0, inliers = 0, inliers_flagged = 0, flagged = 0;
  for (std::size_t i = 0; i < problem.observations.size(); ++i) {
    const bool outlier = problem.observations[i].outlier;
    flagged += outlier ? 1 : 0;
    if (bundle.gross_outlier[i]) {
      ++gross;
      gross_flagged += outlier ? 1 : 0;
    } else {
      ++inliers;
      inliers_flagged += outlier ? 1 : 0;
    }
  }
  EXPECT_EQ(result.outliers, flagged);
  EXPECT_GT(gross, 20);
  EXPECT_GE(gross_flagged, 0.95 * gross) << "of " << gross;
  EXPECT_LE(inliers_flagged, 0.1 * inliers) << "of " << inliers;
}

TEST(LocalBundleAdjustment, OnlyFixedKeyframesRefinesThePoints) {
  SyntheticBundle bundle = MakeSyntheticBundle(4, 4, 100, 0.0, 22);
  BundleProblem problem = bundle.perturbed;
  const double initial_point_error = RmsPointError(problem, bundle.truth);
  LocalBundleAdjustment(TestIntrinsics(), &problem);
  EXPECT_LT(RmsPointError(problem, bundle.truth), 0.2 * initial_point_error);
  for (std::size_t k = 0; k < problem.keyframes.size(); ++k) {
    EXPECT_EQ(problem.keyframes[k].T_cam_world.matrix(),
              bundle.truth.keyframes[k].T_cam_world.matrix());
  }
}

TEST(LocalBundleAdjustment, AbortRaisedBeforehandStopsAtOnce) {
  SyntheticBundle bundle = MakeSyntheticBundle(6, 2, 150, 0.0, 23);
  BundleProblem problem = bundle.perturbed;
  const std::atomic<bool> abort{true};
  BundleAdjustmentOptions options;
  options.abort = &abort;
  const BundleAdjustmentResult result = LocalBundleAdjustment(TestIntrinsics(), &problem, options);
  EXPECT_TRUE(result.aborted);
  EXPECT_EQ(result.final_cost, result.initial_cost);
  for (std::size_t k = 0; k < problem.keyframes.size(); ++k) {
    EXPECT_TRUE(problem.keyframes[k].T_cam_world.isApprox(bundle.perturbed.keyframes[k].T_cam_world,
                                                          1e-12));
  }

  // A flag that stays down changes nothing.
  const std::atomic<bool> no_abort{false};
  options.abort = &no_abort;
  problem = bundle.perturbed;
  EXPECT_FALSE(LocalBundleAdjustment(TestIntrinsics(), &problem, options).aborted);
}

TEST(LocalBundleAdjustment, EmptyProblemReturnsAtOnce) {
  BundleProblem problem;
  BundleKeyFrame fixed_keyframe;
  fixed_keyframe.fixed = true;
  problem.keyframes.push_back(fixed_keyframe);
  const BundleAdjustmentResult result = LocalBundleAdjustment(TestIntrinsics(), &problem);
  EXPECT_EQ(result.initial_cost, 0.0);
  EXPECT_EQ(result.final_cost, 0.0);
  EXPECT_EQ(result.outliers, 0);
}

TEST(LocalBundleAdjustment, RejectsBadIndicesAndInput) {
  const SyntheticBundle bundle = MakeSyntheticBundle(4, 1, 50, 0.0, 24);
  BundleProblem problem = bundle.perturbed;
  problem.observations[5].keyframe = 4;
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem), Error);
  problem = bundle.perturbed;
  problem.observations[5].point = -1;
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem), Error);
  problem = bundle.perturbed;
  problem.points[3].p_world.x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem), Error);
  problem = bundle.perturbed;
  problem.keyframes[2].T_cam_world.translation().z() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem), Error);
  problem = bundle.perturbed;
  problem.observations[0].information = -1.0;
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem), Error);
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), nullptr), Error);

  BundleAdjustmentOptions options;
  options.threads = 0;
  EXPECT_THROW(options.Check(), Error);
  options = BundleAdjustmentOptions();
  options.first_iterations = -1;
  EXPECT_THROW(options.Check(), Error);
  options = BundleAdjustmentOptions();
  options.huber_mono = 0.0;
  EXPECT_THROW(options.Check(), Error);
  problem = bundle.perturbed;
  EXPECT_THROW(LocalBundleAdjustment(TestIntrinsics(), &problem, options), Error);
  EXPECT_NO_THROW(BundleAdjustmentOptions().Check());
}

}  // namespace
}  // namespace rgbds::slam

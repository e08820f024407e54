#include "rgbds/slam/optim/pose_optimization.h"

#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

using testing::TestIntrinsics;

struct Correspondences {
  Pose T_cam_world_true;
  std::vector<PoseObservation> observations;
  std::vector<bool> gross_outlier;
};

// `count` points 1 to 6 m in front of a camera, seen with 1-pixel noise (information 1); a
// fraction `outlier_ratio` of the keypoints is moved 20 to 100 pixels away (wrong matches).
Correspondences MakeCorrespondences(int count, double outlier_ratio, bool with_depth,
                                    unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> pixel_noise(0.0, 1.0);
  const RgbdIntrinsics intrinsics = TestIntrinsics();
  Correspondences correspondences;
  correspondences.T_cam_world_true =
      MakePose(testing::RandomRotation(random), Eigen::Vector3d(0.5, -0.3, 1.2));
  const Pose T_world_cam = correspondences.T_cam_world_true.inverse();
  for (int i = 0; i < count; ++i) {
    const double depth = 1.0 + 5.0 * unit(random);
    const double u = testing::kImageWidth * unit(random);
    const double v = testing::kImageHeight * unit(random);
    const Eigen::Vector3d p_cam((u - intrinsics.cx) / intrinsics.fx * depth,
                                (v - intrinsics.cy) / intrinsics.fy * depth, depth);
    Eigen::Vector3d measured =
        testing::Project(intrinsics, p_cam) +
        Eigen::Vector3d(pixel_noise(random), pixel_noise(random), pixel_noise(random));
    const bool gross = unit(random) < outlier_ratio;
    if (gross) {
      const double angle = 2.0 * 3.14159265358979323846 * unit(random);
      const double distance = 20.0 + 80.0 * unit(random);
      measured.x() += distance * std::cos(angle);
      measured.y() += distance * std::sin(angle);
      measured.z() = measured.x() - intrinsics.bf / depth;
    }
    PoseObservation observation;
    observation.p_world = T_world_cam * p_cam;
    observation.pixel = measured.head<2>();
    observation.u_right = with_depth ? std::optional<double>(measured.z()) : std::nullopt;
    observation.information = 1.0;
    correspondences.observations.push_back(observation);
    correspondences.gross_outlier.push_back(gross);
  }
  return correspondences;
}

struct FlagCounts {
  int gross_flagged = 0;
  int gross = 0;
  int inliers_flagged = 0;
  int inliers = 0;
};

FlagCounts CountFlags(const Correspondences& correspondences) {
  FlagCounts counts;
  for (std::size_t i = 0; i < correspondences.observations.size(); ++i) {
    const bool flagged = correspondences.observations[i].outlier;
    if (correspondences.gross_outlier[i]) {
      ++counts.gross;
      counts.gross_flagged += flagged ? 1 : 0;
    } else {
      ++counts.inliers;
      counts.inliers_flagged += flagged ? 1 : 0;
    }
  }
  return counts;
}

void ExpectRecoversPose(bool with_depth, unsigned seed) {
  Correspondences correspondences = MakeCorrespondences(300, 0.2, with_depth, seed);
  std::mt19937 random(seed + 100);
  Pose T_cam_world = testing::Perturb(correspondences.T_cam_world_true, 0.10,
                                      5.0 * 3.14159265358979323846 / 180.0, random);
  ASSERT_GT(testing::CentreError(T_cam_world, correspondences.T_cam_world_true), 0.05);

  const PoseOptimizationResult result =
      OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);

  EXPECT_LT(testing::CentreError(T_cam_world, correspondences.T_cam_world_true), 0.01);
  EXPECT_LT(testing::RotationErrorDeg(T_cam_world, correspondences.T_cam_world_true), 0.1);
  const FlagCounts counts = CountFlags(correspondences);
  EXPECT_EQ(result.inliers + result.outliers, 300);
  EXPECT_EQ(result.outliers, counts.gross_flagged + counts.inliers_flagged);
  EXPECT_GE(counts.gross_flagged, 0.95 * counts.gross) << "of " << counts.gross;
  // The 95 % chi-square threshold flags about 5 % of the true inliers by design.
  EXPECT_LE(counts.inliers_flagged, 0.1 * counts.inliers) << "of " << counts.inliers;
}

TEST(OptimizePose, RecoversRgbdPoseDespiteOutliers) {
  for (unsigned seed : {1u, 2u, 3u}) ExpectRecoversPose(/*with_depth=*/true, seed);
}

TEST(OptimizePose, RecoversMonoPoseDespiteOutliers) {
  for (unsigned seed : {4u, 5u, 6u}) ExpectRecoversPose(/*with_depth=*/false, seed);
}

TEST(OptimizePose, MixedMonoAndRgbdObservations) {
  Correspondences correspondences = MakeCorrespondences(300, 0.2, true, 9);
  for (std::size_t i = 0; i < correspondences.observations.size(); i += 3) {
    correspondences.observations[i].u_right.reset();
  }
  std::mt19937 random(10);
  Pose T_cam_world = testing::Perturb(correspondences.T_cam_world_true, 0.1, 0.087, random);
  OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);
  EXPECT_LT(testing::CentreError(T_cam_world, correspondences.T_cam_world_true), 0.01);
  EXPECT_LT(testing::RotationErrorDeg(T_cam_world, correspondences.T_cam_world_true), 0.1);
}

// Depth-weighted observations (disparity sigma 0.1 px, the sensor model's) whose measured
// disparities are off by Gaussian errors of `spread` times that sigma: 1 is a frame the model
// fits, 6 one whose depths disagree with the map (colour and depth taken apart in fast motion).
Correspondences DepthWeightedCorrespondences(double spread, unsigned seed) {
  Correspondences correspondences = MakeCorrespondences(300, 0.0, true, seed);
  const RgbdIntrinsics intrinsics = TestIntrinsics();
  constexpr double kSigma = 0.1;
  std::mt19937 random(seed + 50);
  std::normal_distribution<double> error(0.0, spread * kSigma);
  for (PoseObservation& observation : correspondences.observations) {
    const double z = (correspondences.T_cam_world_true * observation.p_world).z();
    observation.u_right = observation.pixel.x() - (intrinsics.bf / z + error(random));
    observation.disparity_information = 1.0 / (kSigma * kSigma);
  }
  return correspondences;
}

// The same correspondences solved from the same start with the sensor model's depth sigmas alone
// (`fixed`) and with the adaptive depth noise (the default).
struct BothWays {
  PoseOptimizationResult fixed, adaptive;
  Pose T_fixed, T_adaptive;
};

BothWays SolveBothWays(const Correspondences& correspondences, const Pose& start) {
  BothWays both{{}, {}, start, start};
  std::vector<PoseObservation> fixed = correspondences.observations;
  PoseOptimizationOptions options;
  options.adaptive_depth_noise = false;
  both.fixed = OptimizePose(TestIntrinsics(), &fixed, &both.T_fixed, options);
  std::vector<PoseObservation> adaptive = correspondences.observations;
  both.adaptive = OptimizePose(TestIntrinsics(), &adaptive, &both.T_adaptive);
  return both;
}

TEST(OptimizePose, AdaptiveDepthNoiseKeepsMatchesWhoseDepthsDisagree) {
  for (unsigned seed : {21u, 22u}) {
    const Correspondences correspondences = DepthWeightedCorrespondences(6.0, seed);
    std::mt19937 random(seed);
    const BothWays both = SolveBothWays(
        correspondences, testing::Perturb(correspondences.T_cam_world_true, 0.05, 0.05, random));
    EXPECT_LT(both.fixed.inliers, 150) << "the sensor model alone should reject most";
    EXPECT_EQ(both.fixed.depth_noise_scale, 1.0);
    EXPECT_GE(both.adaptive.inliers, 270);
    EXPECT_GT(both.adaptive.depth_noise_scale, 4.5);
    EXPECT_LT(both.adaptive.depth_noise_scale, 7.5);
    EXPECT_LT(testing::CentreError(both.T_adaptive, correspondences.T_cam_world_true), 0.01);
    EXPECT_LT(testing::RotationErrorDeg(both.T_adaptive, correspondences.T_cam_world_true), 0.1);
  }
}

TEST(OptimizePose, AdaptiveDepthNoiseLeavesAFrameTheModelFits) {
  const Correspondences correspondences = DepthWeightedCorrespondences(1.0, 31);
  std::mt19937 random(31);
  const BothWays both = SolveBothWays(
      correspondences, testing::Perturb(correspondences.T_cam_world_true, 0.05, 0.05, random));
  EXPECT_LT(both.adaptive.depth_noise_scale, 1.2);
  EXPECT_GE(both.adaptive.inliers, 270);
  EXPECT_NEAR(both.adaptive.inliers, both.fixed.inliers, 10);
  EXPECT_LT(testing::CentreError(both.T_adaptive, correspondences.T_cam_world_true), 0.005);
  EXPECT_LT(testing::CentreError(both.T_adaptive, both.T_fixed), 0.002);
}

TEST(OptimizePose, FewerThanThreeObservationsLeaveThePoseAndFlagAll) {
  Correspondences correspondences = MakeCorrespondences(2, 0.0, true, 12);
  Pose T_cam_world = Pose::Identity();
  const PoseOptimizationResult result =
      OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);
  EXPECT_TRUE(T_cam_world.isApprox(Pose::Identity(), 0.0));
  EXPECT_EQ(result.inliers, 0);
  EXPECT_EQ(result.outliers, 2);
  for (const PoseObservation& observation : correspondences.observations) {
    EXPECT_TRUE(observation.outlier);
  }

  std::vector<PoseObservation> none;
  EXPECT_EQ(OptimizePose(TestIntrinsics(), &none, &T_cam_world).outliers, 0);
}

TEST(OptimizePose, FewerThanThreeLeftInKeepsThePoseAndClassifiesAll) {
  Correspondences correspondences = MakeCorrespondences(20, 0.0, true, 16);
  for (std::size_t i = 2; i < correspondences.observations.size(); ++i) {
    correspondences.observations[i].outlier = true;
  }
  const Pose T_cam_world_start = correspondences.T_cam_world_true;
  Pose T_cam_world = T_cam_world_start;
  const PoseOptimizationResult result =
      OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);
  EXPECT_EQ(T_cam_world.matrix(), T_cam_world_start.matrix());
  // At the true pose the flags come from the chi-square: nearly all are inliers.
  EXPECT_GE(result.inliers, 16);
}

TEST(OptimizePose, PointsBehindTheCameraAreOutliers) {
  Correspondences correspondences = MakeCorrespondences(50, 0.0, true, 13);
  // Mirror one point through the camera centre: it projects where it did, from behind.
  PoseObservation& behind = correspondences.observations[7];
  const Pose& T_cam_world_true = correspondences.T_cam_world_true;
  behind.p_world = T_cam_world_true.inverse() * (-(T_cam_world_true * behind.p_world));
  Pose T_cam_world = T_cam_world_true;
  OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);
  EXPECT_TRUE(correspondences.observations[7].outlier);
  EXPECT_LT(testing::CentreError(T_cam_world, T_cam_world_true), 0.01);
}

TEST(OptimizePose, OutliersCanBeReadmitted) {
  // Flagged on input (e.g. by the caller's previous frame) but consistent with the pose: left out
  // of the first round only.
  Correspondences correspondences = MakeCorrespondences(100, 0.0, true, 14);
  for (int i = 0; i < 10; ++i) correspondences.observations[i].outlier = true;
  Pose T_cam_world = correspondences.T_cam_world_true;
  const PoseOptimizationResult result =
      OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world);
  EXPECT_GE(result.inliers, 85);
  int readmitted = 0;
  for (int i = 0; i < 10; ++i) readmitted += correspondences.observations[i].outlier ? 0 : 1;
  EXPECT_GE(readmitted, 8);
}

TEST(OptimizePose, RejectsBadOptionsAndInput) {
  Correspondences correspondences = MakeCorrespondences(10, 0.0, true, 15);
  Pose T_cam_world = correspondences.T_cam_world_true;
  PoseOptimizationOptions options;
  options.rounds = 0;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world, options),
               Error);
  options = PoseOptimizationOptions();
  options.iterations_per_round = 0;
  EXPECT_THROW(options.Check(), Error);
  options = PoseOptimizationOptions();
  options.huber_rgbd = -1.0;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_NO_THROW(PoseOptimizationOptions().Check());

  RgbdIntrinsics bad_intrinsics = TestIntrinsics();
  bad_intrinsics.fx = 0.0;
  EXPECT_THROW(OptimizePose(bad_intrinsics, &correspondences.observations, &T_cam_world), Error);

  correspondences.observations[3].p_world.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world), Error);
  correspondences.observations[3].p_world.y() = 0.0;
  correspondences.observations[4].information = 0.0;
  EXPECT_THROW(OptimizePose(TestIntrinsics(), &correspondences.observations, &T_cam_world), Error);
  EXPECT_THROW(OptimizePose(TestIntrinsics(), nullptr, &T_cam_world), Error);
}

}  // namespace
}  // namespace rgbds::slam

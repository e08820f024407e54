#include "cost_functions.h"

#include <random>

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include "pose_parameterization.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

using testing::RelativeError;
using testing::TestIntrinsics;

// The residual written plainly with Eigen on Jets: the reference for the analytic Jacobians.
template <int kResiduals>
struct ReferenceReprojection {
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> R_cam_world(pose);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_cam_world(pose + 4);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_world(point);
    const Eigen::Matrix<T, 3, 1> p_cam = R_cam_world * p_world + t_cam_world;
    const T u = intrinsics.fx * p_cam.x() / p_cam.z() + intrinsics.cx;
    const T v = intrinsics.fy * p_cam.y() / p_cam.z() + intrinsics.cy;
    residuals[0] = sqrt_information * (observed[0] - u);
    residuals[1] = sqrt_information * (observed[1] - v);
    if constexpr (kResiduals == 3) {
      if (sqrt_disparity_information > 0.0) {
        // The depth as a disparity: observed (u - u_right) against bf / z.
        residuals[2] =
            sqrt_disparity_information * ((observed[0] - observed[2]) - intrinsics.bf / p_cam.z());
      } else {
        residuals[2] = sqrt_information * (observed[2] - (u - intrinsics.bf / p_cam.z()));
      }
    }
    return true;
  }

  RgbdIntrinsics intrinsics;
  MeasurementVector<kResiduals> observed;
  double sqrt_information;
  double sqrt_disparity_information = 0.0;
};

template <int kResiduals>
struct ReferencePoseOnly {
  template <typename T>
  bool operator()(const T* pose, T* residuals) const {
    const T point[3] = {T(p_world.x()), T(p_world.y()), T(p_world.z())};
    return projection(pose, point, residuals);
  }

  ReferenceReprojection<kResiduals> projection;
  Eigen::Vector3d p_world;
};

// A random pose and a point in front of it, somewhere in the image.
struct Configuration {
  PoseParameters pose;
  Eigen::Vector3d p_world;
  Eigen::Vector3d observed;  // (u, v, u_right), a few pixels off the projection
  double information;
};

Configuration RandomConfiguration(std::mt19937& random) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Pose T_cam_world = MakePose(testing::RandomRotation(random),
                                    Eigen::Vector3d(unit(random), unit(random), unit(random)) * 3);
  const Eigen::Vector3d p_cam(unit(random), 0.7 * unit(random), 3.5 + 2.5 * unit(random));
  Configuration configuration;
  configuration.pose = ToPoseParameters(T_cam_world);
  configuration.p_world = T_cam_world.inverse() * p_cam;
  configuration.observed = testing::Project(TestIntrinsics(), p_cam) +
                           5.0 * Eigen::Vector3d(unit(random), unit(random), unit(random));
  configuration.information = 0.5 + 1.5 * (unit(random) + 1.0);
  return configuration;
}

template <int kResiduals>
MeasurementVector<kResiduals> Measurement(const Configuration& configuration) {
  return configuration.observed.head<kResiduals>();
}

// `disparity_information` > 0: the depth-aware form of the third residual.
template <int kResiduals>
void ExpectPoseOnlyMatchesAutoDiff(double disparity_information = 0.0) {
  std::mt19937 random(7 + kResiduals);
  for (int trial = 0; trial < 100; ++trial) {
    const Configuration configuration = RandomConfiguration(random);
    const PoseOnlyReprojectionCost<kResiduals> analytic(
        TestIntrinsics(), configuration.p_world, Measurement<kResiduals>(configuration),
        configuration.information, disparity_information);
    ceres::AutoDiffCostFunction<ReferencePoseOnly<kResiduals>, kResiduals, kPoseParameterSize>
        reference(new ReferencePoseOnly<kResiduals>{
            {TestIntrinsics(), Measurement<kResiduals>(configuration),
             std::sqrt(configuration.information), std::sqrt(disparity_information)},
            configuration.p_world});

    const double* parameters[1] = {configuration.pose.data()};
    Eigen::Matrix<double, kResiduals, 1> residual, reference_residual;
    Eigen::Matrix<double, kResiduals, kPoseParameterSize, Eigen::RowMajor> jacobian,
        reference_jacobian;
    double* jacobians[1] = {jacobian.data()};
    double* reference_jacobians[1] = {reference_jacobian.data()};
    ASSERT_TRUE(analytic.Evaluate(parameters, residual.data(), jacobians));
    ASSERT_TRUE(reference.Evaluate(parameters, reference_residual.data(), reference_jacobians));
    EXPECT_LT(RelativeError(residual, reference_residual), 1e-12) << "trial " << trial;
    EXPECT_LT(RelativeError(jacobian, reference_jacobian), 1e-9)
        << "trial " << trial << "\nanalytic\n"
        << jacobian << "\nautodiff\n"
        << reference_jacobian;
  }
}

TEST(PoseOnlyReprojectionCost, MonoJacobianMatchesAutoDiff) { ExpectPoseOnlyMatchesAutoDiff<2>(); }

TEST(PoseOnlyReprojectionCost, RgbdJacobianMatchesAutoDiff) { ExpectPoseOnlyMatchesAutoDiff<3>(); }

TEST(PoseOnlyReprojectionCost, DepthAwareRgbdJacobianMatchesAutoDiff) {
  ExpectPoseOnlyMatchesAutoDiff<3>(/*disparity_information=*/250.0);
}

template <int kResiduals>
void ExpectBundleMatchesAutoDiff(double disparity_information = 0.0) {
  std::mt19937 random(17 + kResiduals);
  for (int trial = 0; trial < 100; ++trial) {
    const Configuration configuration = RandomConfiguration(random);
    const BundleReprojectionCost<kResiduals> analytic(
        TestIntrinsics(), Measurement<kResiduals>(configuration), configuration.information,
        disparity_information);
    ceres::AutoDiffCostFunction<ReferenceReprojection<kResiduals>, kResiduals, kPoseParameterSize,
                                3>
        reference(new ReferenceReprojection<kResiduals>{
            TestIntrinsics(), Measurement<kResiduals>(configuration),
            std::sqrt(configuration.information), std::sqrt(disparity_information)});

    const double* parameters[2] = {configuration.pose.data(), configuration.p_world.data()};
    Eigen::Matrix<double, kResiduals, 1> residual, reference_residual;
    Eigen::Matrix<double, kResiduals, kPoseParameterSize, Eigen::RowMajor> jacobian_pose,
        reference_jacobian_pose;
    Eigen::Matrix<double, kResiduals, 3, Eigen::RowMajor> jacobian_point, reference_jacobian_point;
    double* jacobians[2] = {jacobian_pose.data(), jacobian_point.data()};
    double* reference_jacobians[2] = {reference_jacobian_pose.data(),
                                      reference_jacobian_point.data()};
    ASSERT_TRUE(analytic.Evaluate(parameters, residual.data(), jacobians));
    ASSERT_TRUE(reference.Evaluate(parameters, reference_residual.data(), reference_jacobians));
    EXPECT_LT(RelativeError(residual, reference_residual), 1e-12) << "trial " << trial;
    EXPECT_LT(RelativeError(jacobian_pose, reference_jacobian_pose), 1e-9) << "trial " << trial;
    EXPECT_LT(RelativeError(jacobian_point, reference_jacobian_point), 1e-9) << "trial " << trial;

    // Ceres may ask for one block only (the other constant): same values, nothing else written.
    Eigen::Matrix<double, kResiduals, 3, Eigen::RowMajor> point_only;
    double* point_only_jacobians[2] = {nullptr, point_only.data()};
    ASSERT_TRUE(analytic.Evaluate(parameters, residual.data(), point_only_jacobians));
    EXPECT_EQ(point_only, jacobian_point);
  }
}

TEST(BundleReprojectionCost, MonoJacobiansMatchAutoDiff) { ExpectBundleMatchesAutoDiff<2>(); }

TEST(BundleReprojectionCost, RgbdJacobiansMatchAutoDiff) { ExpectBundleMatchesAutoDiff<3>(); }

TEST(BundleReprojectionCost, DepthAwareRgbdJacobiansMatchAutoDiff) {
  ExpectBundleMatchesAutoDiff<3>(/*disparity_information=*/250.0);
}

// Independent of how the ambient coordinates are differentiated: the Jacobian Ceres actually
// uses (ambient Jacobian times the manifold's PlusJacobian) against central differences of the
// residual along the manifold, r(Plus(x, h e_k)).
TEST(PoseOnlyReprojectionCost, TangentJacobianMatchesCentralDifferences) {
  std::mt19937 random(3);
  const PoseManifold manifold;
  for (int trial = 0; trial < 50; ++trial) {
    const Configuration configuration = RandomConfiguration(random);
    const PoseOnlyReprojectionCost<3> cost(TestIntrinsics(), configuration.p_world,
                                           Measurement<3>(configuration),
                                           configuration.information);
    const double* parameters[1] = {configuration.pose.data()};
    Eigen::Vector3d residual;
    Eigen::Matrix<double, 3, kPoseParameterSize, Eigen::RowMajor> ambient_jacobian;
    double* jacobians[1] = {ambient_jacobian.data()};
    ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), jacobians));
    Eigen::Matrix<double, kPoseParameterSize, 6, Eigen::RowMajor> plus_jacobian;
    ASSERT_TRUE(manifold.PlusJacobian(configuration.pose.data(), plus_jacobian.data()));
    const Eigen::Matrix<double, 3, 6> tangent_jacobian = ambient_jacobian * plus_jacobian;

    Eigen::Matrix<double, 3, 6> numeric_jacobian;
    constexpr double kStep = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
      Eigen::Vector3d forward, backward;
      PoseParameters moved;
      const double* moved_parameters[1] = {moved.data()};
      delta[k] = kStep;
      ASSERT_TRUE(manifold.Plus(configuration.pose.data(), delta.data(), moved.data()));
      ASSERT_TRUE(cost.Evaluate(moved_parameters, forward.data(), nullptr));
      delta[k] = -kStep;
      ASSERT_TRUE(manifold.Plus(configuration.pose.data(), delta.data(), moved.data()));
      ASSERT_TRUE(cost.Evaluate(moved_parameters, backward.data(), nullptr));
      numeric_jacobian.col(k) = (forward - backward) / (2.0 * kStep);
    }
    EXPECT_LT(RelativeError(tangent_jacobian, numeric_jacobian), 1e-6) << "trial " << trial;
  }
}

TEST(BundleReprojectionCost, ResidualIsWhitenedObservedMinusProjected) {
  const RgbdIntrinsics intrinsics = TestIntrinsics();
  const PoseParameters identity = ToPoseParameters(Pose::Identity());
  const Eigen::Vector3d p_world(0.4, -0.2, 2.0);
  // Projection: u = 525 * 0.2 + 319.5 = 424.5, v = 520 * -0.1 + 239.5 = 187.5,
  // u_right = 424.5 - 40 / 2 = 404.5.
  const BundleReprojectionCost<3> cost(intrinsics, Eigen::Vector3d(425.5, 185.5, 404.0), 4.0);
  const double* parameters[2] = {identity.data(), p_world.data()};
  Eigen::Vector3d residual;
  ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), nullptr));
  EXPECT_NEAR(residual[0], 2.0 * 1.0, 1e-12);
  EXPECT_NEAR(residual[1], 2.0 * -2.0, 1e-12);
  EXPECT_NEAR(residual[2], 2.0 * -0.5, 1e-12);
  EXPECT_NEAR(ChiSquare(cost, parameters), 4.0 + 16.0 + 1.0, 1e-12);
  EXPECT_EQ(ChiSquareThreshold(cost), kChi2Rgbd);
}

TEST(BundleReprojectionCost, DepthAwareThirdResidualIsTheWhitenedDisparityError) {
  const RgbdIntrinsics intrinsics = TestIntrinsics();
  const PoseParameters identity = ToPoseParameters(Pose::Identity());
  const Eigen::Vector3d p_world(0.4, -0.2, 2.0);
  // Observed disparity 425.5 - 404.0 = 21.5 against bf / z = 40 / 2 = 20; sqrt(100) * 1.5 = 15,
  // whatever the keypoint's own position error (u is 1 pixel off here).
  const BundleReprojectionCost<3> cost(intrinsics, Eigen::Vector3d(425.5, 185.5, 404.0), 4.0,
                                       100.0);
  const double* parameters[2] = {identity.data(), p_world.data()};
  Eigen::Vector3d residual;
  ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), nullptr));
  EXPECT_NEAR(residual[0], 2.0 * 1.0, 1e-12);
  EXPECT_NEAR(residual[1], 2.0 * -2.0, 1e-12);
  EXPECT_NEAR(residual[2], 10.0 * 1.5, 1e-12);
}

TEST(BundleReprojectionCost, FailsForPointOnTheCameraPlane) {
  const PoseParameters identity = ToPoseParameters(Pose::Identity());
  const Eigen::Vector3d p_world(1.0, 1.0, 0.0);
  const BundleReprojectionCost<2> cost(TestIntrinsics(), Eigen::Vector2d(100.0, 100.0), 1.0);
  const double* parameters[2] = {identity.data(), p_world.data()};
  Eigen::Vector2d residual;
  EXPECT_FALSE(cost.Evaluate(parameters, residual.data(), nullptr));
  EXPECT_TRUE(std::isinf(ChiSquare(cost, parameters)));
}

TEST(PoseParameterization, RoundTripsAndPlusMultipliesTheRotationOnTheLeft) {
  std::mt19937 random(11);
  const Pose T_cam_world =
      MakePose(testing::RandomRotation(random), Eigen::Vector3d(0.3, -1.2, 2.5));
  const PoseParameters parameters = ToPoseParameters(T_cam_world);
  EXPECT_TRUE(FromPoseParameters(parameters).isApprox(T_cam_world, 1e-14));

  const PoseManifold manifold;
  EXPECT_EQ(manifold.AmbientSize(), kPoseParameterSize);
  EXPECT_EQ(manifold.TangentSize(), 6);
  // Ceres's quaternion tangent is half the rotation vector.
  const Eigen::Vector3d rotation_vector(0.02, -0.01, 0.03);
  const Eigen::Vector3d translation_step(0.1, 0.2, -0.3);
  Eigen::Matrix<double, 6, 1> delta;
  delta << 0.5 * rotation_vector, translation_step;
  PoseParameters moved;
  ASSERT_TRUE(manifold.Plus(parameters.data(), delta.data(), moved.data()));
  const Pose expected = MakePose(
      Eigen::AngleAxisd(rotation_vector.norm(), rotation_vector.normalized()).toRotationMatrix() *
          T_cam_world.linear(),
      T_cam_world.translation() + translation_step);
  EXPECT_TRUE(FromPoseParameters(moved).isApprox(expected, 1e-12));
}

}  // namespace
}  // namespace rgbds::slam

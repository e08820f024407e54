#include "relative_pose_cost.h"

#include <random>

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>
#include <gtest/gtest.h>

#include "pose_parameterization.h"
#include "rgbds/core/units.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

using testing::RelativeError;

// The residual written plainly with Eigen on jets, the rotation logarithm from Ceres: the
// reference for the analytic Jacobians.
struct ReferenceRelativePose {
  template <typename T>
  bool operator()(const T* from, const T* to, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_from(from);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_from(from + 4);
    const Eigen::Map<const Eigen::Quaternion<T>> q_to(to);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_to(to + 4);
    const Eigen::Quaternion<T> q_measured_inverse = q_measured.conjugate().cast<T>();
    const Eigen::Quaternion<T> q_from_to = q_from * q_to.conjugate();
    const Eigen::Quaternion<T> q_error = q_measured_inverse * q_from_to;
    const T q_error_wxyz[4] = {q_error.w(), q_error.x(), q_error.y(), q_error.z()};
    T rotation_vector[3];
    ceres::QuaternionToAngleAxis(q_error_wxyz, rotation_vector);
    const Eigen::Matrix<T, 3, 1> t_error =
        q_measured_inverse * (t_from - q_from_to * t_to - t_measured.cast<T>());
    for (int k = 0; k < 3; ++k) {
      residuals[k] = weight * rotation_vector[k];
      residuals[3 + k] = weight * translation_weight * t_error[k];
    }
    return true;
  }

  Eigen::Quaterniond q_measured;
  Eigen::Vector3d t_measured;
  double weight;
  double translation_weight;
};

struct RelativeConfiguration {
  Pose T_from;  // T_cam_from_world
  Pose T_to;
  Pose T_from_to_measured;
  double weight;
  double translation_weight;
};

// Random poses and a measurement `error_angle_rad` and up to 10 cm off the poses' relative pose.
RelativeConfiguration RandomRelativeConfiguration(double error_angle_rad, std::mt19937& random) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  RelativeConfiguration configuration;
  configuration.T_from = MakePose(testing::RandomRotation(random),
                                  Eigen::Vector3d(unit(random), unit(random), unit(random)) * 3);
  configuration.T_to = MakePose(testing::RandomRotation(random),
                                Eigen::Vector3d(unit(random), unit(random), unit(random)) * 3);
  configuration.T_from_to_measured =
      testing::Perturb(configuration.T_from * configuration.T_to.inverse(),
                       0.1 * std::abs(unit(random)), error_angle_rad, random);
  configuration.weight = 1.5 + unit(random);
  configuration.translation_weight = 2.0 + unit(random);
  return configuration;
}

RelativePoseCost MakeCost(const RelativeConfiguration& configuration) {
  return RelativePoseCost(configuration.T_from_to_measured, configuration.weight,
                          configuration.translation_weight);
}

using Residual = Eigen::Matrix<double, 6, 1>;
using BlockJacobian = Eigen::Matrix<double, 6, kPoseParameterSize, Eigen::RowMajor>;

// Analytic against autodiff in the ambient coordinates, for `negate_*` also with the blocks'
// quaternions negated (same poses, other hemisphere: the sign flip inside the logarithm).
void ExpectMatchesAutoDiff(double error_angle_rad, bool negate_from, bool negate_to,
                           unsigned seed) {
  std::mt19937 random(seed);
  for (int trial = 0; trial < 50; ++trial) {
    const RelativeConfiguration configuration =
        RandomRelativeConfiguration(error_angle_rad, random);
    const RelativePoseCost analytic = MakeCost(configuration);
    const Eigen::Quaterniond q_measured(configuration.T_from_to_measured.linear());
    ceres::AutoDiffCostFunction<ReferenceRelativePose, 6, kPoseParameterSize, kPoseParameterSize>
        reference(
            new ReferenceRelativePose{q_measured, configuration.T_from_to_measured.translation(),
                                      configuration.weight, configuration.translation_weight});
    PoseParameters from = ToPoseParameters(configuration.T_from);
    PoseParameters to = ToPoseParameters(configuration.T_to);
    for (int k = 0; k < 4; ++k) {
      if (negate_from) from[k] = -from[k];
      if (negate_to) to[k] = -to[k];
    }
    const double* parameters[2] = {from.data(), to.data()};
    Residual residual, reference_residual;
    BlockJacobian jacobian_from, jacobian_to, reference_from, reference_to;
    double* jacobians[2] = {jacobian_from.data(), jacobian_to.data()};
    double* reference_jacobians[2] = {reference_from.data(), reference_to.data()};
    ASSERT_TRUE(analytic.Evaluate(parameters, residual.data(), jacobians));
    ASSERT_TRUE(reference.Evaluate(parameters, reference_residual.data(), reference_jacobians));
    // Absolutely: the near-identity error quaternion comes out of products of arbitrary ones,
    // whose rounding (vectorised here, scalar on jets) leaves 1e-16 whatever its size.
    EXPECT_LT((residual - reference_residual).norm(), 1e-12) << "trial " << trial;
    EXPECT_LT(RelativeError(jacobian_from, reference_from), 1e-9)
        << "trial " << trial << "\nanalytic\n"
        << jacobian_from << "\nautodiff\n"
        << reference_from;
    EXPECT_LT(RelativeError(jacobian_to, reference_to), 1e-9) << "trial " << trial << "\nanalytic\n"
                                                              << jacobian_to << "\nautodiff\n"
                                                              << reference_to;

    // Ceres may ask for one block only (the other held constant).
    BlockJacobian to_only;
    double* to_only_jacobians[2] = {nullptr, to_only.data()};
    ASSERT_TRUE(analytic.Evaluate(parameters, residual.data(), to_only_jacobians));
    EXPECT_EQ(to_only, jacobian_to);
  }
}

// Errors of 0.001 degrees (the series branch of the logarithm), a few degrees (where the solver
// works) and large ones (up to the 180-degree end of the closed form).
TEST(RelativePoseCost, JacobiansMatchAutoDiffForTinyErrors) {
  ExpectMatchesAutoDiff(1e-5 * kPi / 180.0, false, false, 1);
  ExpectMatchesAutoDiff(1e-3 * kPi / 180.0, false, false, 2);
}

TEST(RelativePoseCost, JacobiansMatchAutoDiffForSmallErrors) {
  ExpectMatchesAutoDiff(3.0 * kPi / 180.0, false, false, 3);
  // Either side of the switch to the series (|v| = 1e-3 is an angle of 0.1146 degrees).
  ExpectMatchesAutoDiff(0.114 * kPi / 180.0, false, false, 4);
  ExpectMatchesAutoDiff(0.115 * kPi / 180.0, false, false, 5);
}

TEST(RelativePoseCost, JacobiansMatchAutoDiffForLargeErrors) {
  ExpectMatchesAutoDiff(90.0 * kPi / 180.0, false, false, 6);
  ExpectMatchesAutoDiff(170.0 * kPi / 180.0, false, false, 7);
}

TEST(RelativePoseCost, JacobiansMatchAutoDiffOnEitherQuaternionHemisphere) {
  ExpectMatchesAutoDiff(3.0 * kPi / 180.0, true, false, 8);
  ExpectMatchesAutoDiff(3.0 * kPi / 180.0, false, true, 9);
  ExpectMatchesAutoDiff(3.0 * kPi / 180.0, true, true, 10);
}

// Independent of how the ambient coordinates are differentiated: the Jacobian Ceres uses
// (ambient times PlusJacobian) against central differences of the residual along the manifold.
TEST(RelativePoseCost, TangentJacobiansMatchCentralDifferences) {
  std::mt19937 random(11);
  const PoseManifold manifold;
  for (int trial = 0; trial < 50; ++trial) {
    const RelativeConfiguration configuration = RandomRelativeConfiguration(0.1, random);
    const RelativePoseCost cost = MakeCost(configuration);
    PoseParameters blocks[2] = {ToPoseParameters(configuration.T_from),
                                ToPoseParameters(configuration.T_to)};
    const double* parameters[2] = {blocks[0].data(), blocks[1].data()};
    Residual residual;
    BlockJacobian ambient[2];
    double* jacobians[2] = {ambient[0].data(), ambient[1].data()};
    ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), jacobians));
    for (int block = 0; block < 2; ++block) {
      Eigen::Matrix<double, kPoseParameterSize, 6, Eigen::RowMajor> plus_jacobian;
      ASSERT_TRUE(manifold.PlusJacobian(blocks[block].data(), plus_jacobian.data()));
      const Eigen::Matrix<double, 6, 6> tangent_jacobian = ambient[block] * plus_jacobian;
      Eigen::Matrix<double, 6, 6> numeric_jacobian;
      constexpr double kStep = 1e-6;
      for (int k = 0; k < 6; ++k) {
        Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
        Residual forward, backward;
        PoseParameters moved[2] = {blocks[0], blocks[1]};
        const double* moved_parameters[2] = {moved[0].data(), moved[1].data()};
        delta[k] = kStep;
        ASSERT_TRUE(manifold.Plus(blocks[block].data(), delta.data(), moved[block].data()));
        ASSERT_TRUE(cost.Evaluate(moved_parameters, forward.data(), nullptr));
        delta[k] = -kStep;
        ASSERT_TRUE(manifold.Plus(blocks[block].data(), delta.data(), moved[block].data()));
        ASSERT_TRUE(cost.Evaluate(moved_parameters, backward.data(), nullptr));
        numeric_jacobian.col(k) = (forward - backward) / (2.0 * kStep);
      }
      EXPECT_LT(RelativeError(tangent_jacobian, numeric_jacobian), 1e-6)
          << "trial " << trial << " block " << block;
    }
  }
}

// The residual is the rotation vector and translation of T_from_to_measured^-1 T_from T_to^-1,
// scaled: checked against Eigen's angle-axis of that transform.
TEST(RelativePoseCost, ResidualIsTheScaledErrorTransform) {
  std::mt19937 random(12);
  for (int trial = 0; trial < 20; ++trial) {
    const RelativeConfiguration configuration = RandomRelativeConfiguration(0.5, random);
    const RelativePoseCost cost = MakeCost(configuration);
    const PoseParameters from = ToPoseParameters(configuration.T_from);
    const PoseParameters to = ToPoseParameters(configuration.T_to);
    const double* parameters[2] = {from.data(), to.data()};
    Residual residual;
    ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), nullptr));
    const Pose error = configuration.T_from_to_measured.inverse() * configuration.T_from *
                       configuration.T_to.inverse();
    const Eigen::AngleAxisd rotation_error(error.linear());
    Residual expected;
    expected << configuration.weight * rotation_error.angle() * rotation_error.axis(),
        configuration.weight * configuration.translation_weight * error.translation();
    EXPECT_LT((residual - expected).norm(), 1e-12) << "trial " << trial;
  }

  // The measured relative pose itself: zero.
  const RelativeConfiguration configuration = RandomRelativeConfiguration(0.0, random);
  const RelativePoseCost cost(configuration.T_from * configuration.T_to.inverse(), 2.0, 3.0);
  const PoseParameters from = ToPoseParameters(configuration.T_from);
  const PoseParameters to = ToPoseParameters(configuration.T_to);
  const double* parameters[2] = {from.data(), to.data()};
  Residual residual;
  ASSERT_TRUE(cost.Evaluate(parameters, residual.data(), nullptr));
  EXPECT_LT(residual.norm(), 1e-14);
}

}  // namespace
}  // namespace rgbds::slam

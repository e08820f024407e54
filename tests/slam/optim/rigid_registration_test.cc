#include "rgbds/slam/optim/rigid_registration.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

Pose TrueTransform() {
  return MakePose(
      Eigen::AngleAxisd(25.0 * kPi / 180.0, Eigen::Vector3d(0.2, 1.0, -0.3).normalized())
          .toRotationMatrix(),
      Eigen::Vector3d(0.4, -0.1, 0.3));
}

// Matched points of two RGB-D frames: b_i in camera b, 1 to 5 m deep inside a 60 x 45 degree
// field of view, a_i = T_a_b b_i plus isotropic noise of `noise_per_metre` x depth per axis,
// bounded by 3.5 sigma (the 99 % quantile of a 3-dof chi-square is 3.37 sigma). The first
// `num_outliers` pairs are wrong matches: a_i is the image of another random point.
struct Matches {
  std::vector<Eigen::Vector3d> a;
  std::vector<Eigen::Vector3d> b;
  std::vector<double> max_error;
  std::vector<bool> outlier;
};

Matches MakeMatches(int count, int num_outliers, double noise_per_metre, const Pose& T_a_b,
                    unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto random_point = [&]() {
    const double depth = 3.0 + 2.0 * unit(random);
    return Eigen::Vector3d(0.58 * depth * unit(random), 0.41 * depth * unit(random), depth);
  };
  Matches matches;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d b = random_point();
    const double sigma = std::max(noise_per_metre * b.z(), 1e-6);
    const bool outlier = i < num_outliers;
    const Eigen::Vector3d a_point = T_a_b * (outlier ? random_point() : b);
    matches.b.push_back(b);
    matches.a.push_back(a_point +
                        noise_per_metre * b.z() *
                            Eigen::Vector3d(normal(random), normal(random), normal(random)));
    matches.max_error.push_back(3.5 * sigma);
    matches.outlier.push_back(outlier);
  }
  return matches;
}

double TranslationError(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

TEST(AlignRigid, RecoversAnExactTransform) {
  const Matches matches = MakeMatches(50, 0, 0.0, TrueTransform(), 1);
  Pose T_a_b;
  ASSERT_TRUE(AlignRigid(matches.a, matches.b, &T_a_b));
  EXPECT_LT((T_a_b.matrix() - TrueTransform().matrix()).cwiseAbs().maxCoeff(), 1e-9);

  // Three pairs are enough.
  const std::vector<Eigen::Vector3d> a(matches.a.begin(), matches.a.begin() + 3);
  const std::vector<Eigen::Vector3d> b(matches.b.begin(), matches.b.begin() + 3);
  ASSERT_TRUE(AlignRigid(a, b, &T_a_b));
  EXPECT_LT((T_a_b.matrix() - TrueTransform().matrix()).cwiseAbs().maxCoeff(), 1e-9);
}

// Coplanar points leave the sign of the third singular vector free: without the reflection fix
// half such sets come out mirrored.
TEST(AlignRigid, CoplanarPointsGiveARotationNotAReflection) {
  std::mt19937 random(2);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose T_a_b =
        MakePose(testing::RandomRotation(random), Eigen::Vector3d(unit(random), unit(random), 1));
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < 10; ++i) {
      b.emplace_back(unit(random), unit(random), 2.0);
      a.push_back(T_a_b * b.back());
    }
    Pose estimate;
    ASSERT_TRUE(AlignRigid(a, b, &estimate));
    EXPECT_NEAR(estimate.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((estimate.matrix() - T_a_b.matrix()).cwiseAbs().maxCoeff(), 1e-9) << trial;
  }
}

TEST(AlignRigid, RejectsCollinearCoincidentAndTooFewPoints) {
  const Pose T_a_b = TrueTransform();
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 10; ++i) {
    b.push_back(Eigen::Vector3d(0.1, 0.2, 1.0) + 0.3 * i * Eigen::Vector3d(1.0, -2.0, 0.5));
    a.push_back(T_a_b * b.back());
  }
  Pose estimate = Pose::Identity();
  EXPECT_FALSE(AlignRigid(a, b, &estimate));
  EXPECT_TRUE(estimate.isApprox(Pose::Identity()));

  // Nearly collinear: 1e-7 of the length off the line.
  b[4] += 1e-7 * Eigen::Vector3d(2.0, 1.0, 0.0);
  a[4] = T_a_b * b[4];
  EXPECT_FALSE(AlignRigid(a, b, &estimate));

  const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_FALSE(AlignRigid(same, same, &estimate));

  const std::vector<Eigen::Vector3d> two_b = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 1)};
  const std::vector<Eigen::Vector3d> two_a = {T_a_b * two_b[0], T_a_b * two_b[1]};
  EXPECT_FALSE(AlignRigid(two_a, two_b, &estimate));
  EXPECT_FALSE(AlignRigid({}, {}, &estimate));
}

TEST(AlignRigid, RejectsBadInput) {
  const Matches matches = MakeMatches(10, 0, 0.0, TrueTransform(), 3);
  Pose T_a_b;
  std::vector<Eigen::Vector3d> a = matches.a;
  a.pop_back();
  EXPECT_THROW(AlignRigid(a, matches.b, &T_a_b), Error);
  a = matches.a;
  a[2].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(AlignRigid(a, matches.b, &T_a_b), Error);
  EXPECT_THROW(AlignRigid(matches.a, matches.b, nullptr), Error);
}

TEST(RegisterRigidRansac, RecoversAnExactTransformAmongOutliers) {
  // Noise-free inliers (the bound is then 3.5 um), 30 % outliers.
  const Matches matches = MakeMatches(100, 30, 0.0, TrueTransform(), 4);
  const RigidRegistration registration =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error);
  ASSERT_TRUE(registration.found);
  EXPECT_LT((registration.T_a_b.matrix() - TrueTransform().matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(registration.inlier_count, 70);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(registration.inliers[i], !matches.outlier[i]) << i;
}

TEST(RegisterRigidRansac, RecoversTheTransformWithHalfOutliersAndNoise) {
  // 200 pairs, 100 of them wrong, 3 mm of noise per axis per metre of depth (3 to 15 mm).
  const Matches matches = MakeMatches(200, 100, 3e-3, TrueTransform(), 5);
  const RigidRegistration registration =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error);
  ASSERT_TRUE(registration.found);
  const double rotation_error = testing::RotationErrorDeg(registration.T_a_b, TrueTransform());
  const double translation_error = TranslationError(registration.T_a_b, TrueTransform());
  // Measured: 0.029 degrees and 2.5 mm (the rotation error times the 3 m to the centroid).
  EXPECT_LT(rotation_error, 0.2);
  EXPECT_LT(translation_error, 5e-3);
  int flagged_outliers = 0;
  int kept_inliers = 0;
  for (int i = 0; i < 200; ++i) {
    if (matches.outlier[i] && !registration.inliers[i]) ++flagged_outliers;
    if (!matches.outlier[i] && registration.inliers[i]) ++kept_inliers;
  }
  EXPECT_EQ(flagged_outliers, 100);
  // 99 % are within the bound of the true transform, a little fewer of the estimate's (99 of
  // the 100 measured).
  EXPECT_GE(kept_inliers, 95);
  EXPECT_EQ(registration.inlier_count, kept_inliers + 100 - flagged_outliers);
  // 50 % inliers: about 35 samples for p = 0.99 (36 measured), far fewer than max_iterations.
  EXPECT_LT(registration.iterations, RigidRansacOptions().max_iterations);
}

TEST(RegisterRigidRansac, TooFewInliersIsNotARegistration) {
  // 15 consistent pairs among 200: below min_inliers = 20.
  const Matches matches = MakeMatches(200, 185, 1e-3, TrueTransform(), 6);
  const RigidRegistration registration =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error);
  EXPECT_FALSE(registration.found);
  EXPECT_LT(registration.inlier_count, RigidRansacOptions().min_inliers);
  EXPECT_EQ(registration.iterations, RigidRansacOptions().max_iterations);

  // Fewer pairs than min_inliers: at once.
  const Matches few = MakeMatches(10, 0, 1e-3, TrueTransform(), 7);
  const RigidRegistration none = RegisterRigidRansac(few.a, few.b, few.max_error);
  EXPECT_FALSE(none.found);
  EXPECT_EQ(none.iterations, 0);
  EXPECT_EQ(none.inliers, std::vector<bool>(10, false));
}

TEST(RegisterRigidRansac, CollinearPointsAreNotARegistration) {
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 50; ++i) {
    b.push_back(Eigen::Vector3d(0.0, 0.0, 1.0) + 0.05 * i * Eigen::Vector3d(1.0, 0.5, 0.2));
    a.push_back(TrueTransform() * b.back());
  }
  const RigidRegistration registration = RegisterRigidRansac(a, b, std::vector<double>(50, 0.01));
  EXPECT_FALSE(registration.found);
  EXPECT_EQ(registration.inlier_count, 0);
}

TEST(RegisterRigidRansac, IsDeterministicForASeed) {
  const Matches matches = MakeMatches(200, 120, 3e-3, TrueTransform(), 8);
  RigidRansacOptions options;
  options.seed = 42;
  const RigidRegistration first =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error, options);
  const RigidRegistration second =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error, options);
  ASSERT_TRUE(first.found);
  EXPECT_EQ(first.T_a_b.matrix(), second.T_a_b.matrix());
  EXPECT_EQ(first.inliers, second.inliers);
  EXPECT_EQ(first.iterations, second.iterations);
  EXPECT_EQ(first.inlier_count, second.inlier_count);

  // Another seed draws other samples (and still finds the transform).
  options.seed = 43;
  const RigidRegistration other =
      RegisterRigidRansac(matches.a, matches.b, matches.max_error, options);
  ASSERT_TRUE(other.found);
  EXPECT_LT(testing::RotationErrorDeg(other.T_a_b, TrueTransform()), 0.3);
}

// The message names what is wrong.
void ExpectRegistrationErrorMentioning(const Matches& matches, const std::string& expected,
                                       const RigidRansacOptions& options = {}) {
  try {
    RegisterRigidRansac(matches.a, matches.b, matches.max_error, options);
    ADD_FAILURE() << "no rgbds::Error, expected one mentioning '" << expected << "'";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
  }
}

TEST(RegisterRigidRansac, RejectsBadInput) {
  const Matches matches = MakeMatches(30, 0, 1e-3, TrueTransform(), 9);
  Matches bad = matches;
  bad.b.pop_back();
  ExpectRegistrationErrorMentioning(bad, "30 points in a and 29 in b");
  bad = matches;
  bad.max_error.push_back(0.01);
  ExpectRegistrationErrorMentioning(bad, "31 error bounds for 30 pairs");
  bad = matches;
  bad.max_error[4] = 0.0;
  ExpectRegistrationErrorMentioning(bad, "pair 4 has max_error 0");
  bad = matches;
  bad.max_error[5] = std::numeric_limits<double>::infinity();
  ExpectRegistrationErrorMentioning(bad, "pair 5 has max_error inf");
  bad = matches;
  bad.b[6].z() = std::numeric_limits<double>::quiet_NaN();
  ExpectRegistrationErrorMentioning(bad, "pair 6 has a non-finite point");

  RigidRansacOptions options;
  options.probability = 1.0;
  ExpectRegistrationErrorMentioning(matches, "probability is 1", options);
  options = RigidRansacOptions();
  options.min_inliers = 2;
  ExpectRegistrationErrorMentioning(matches, "min_inliers is 2", options);
  options = RigidRansacOptions();
  options.max_iterations = 0;
  ExpectRegistrationErrorMentioning(matches, "max_iterations is 0", options);
  options = RigidRansacOptions();
  options.refinement_rounds = -1;
  ExpectRegistrationErrorMentioning(matches, "refinement_rounds is -1", options);
  EXPECT_NO_THROW(RigidRansacOptions().Check());
}

}  // namespace
}  // namespace rgbds::slam

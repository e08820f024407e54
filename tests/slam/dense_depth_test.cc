#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <ceres/manifold.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "../../src/slam/optim/dense_depth_cost.h"
#include "rgbds/core/camera.h"
#include "rgbds/core/error.h"
#include "rgbds/slam/dense_depth_sampler.h"
#include "rgbds/slam/optim/dense_depth_alignment.h"
#include "rgbds/slam/optim/pose_optimization.h"

namespace rgbds::slam {
namespace {

constexpr double kPi = 3.14159265358979323846;

PinholeCamera TestCamera(const Distortion& distortion = {}) {
  return PinholeCamera(640, 480, 525.0, 520.0, 319.5, 239.5, distortion);
}

// A plane n . x = d in the world.
struct Plane {
  Eigen::Vector3d normal;
  double offset;
};

// The inside of a 4 x 3 x 6 m room with a 0.6 m box standing on its floor: the planes of the
// walls, and the box as an axis-aligned cube.
struct Room {
  std::vector<Plane> walls = {{Eigen::Vector3d::UnitX(), -2.0}, {-Eigen::Vector3d::UnitX(), -2.0},
                              {Eigen::Vector3d::UnitY(), -1.5}, {-Eigen::Vector3d::UnitY(), -1.5},
                              {Eigen::Vector3d::UnitZ(), -1.0}, {-Eigen::Vector3d::UnitZ(), -5.0}};
  Eigen::Vector3d box_min{-0.5, 0.9, 2.0};
  Eigen::Vector3d box_max{0.1, 1.5, 2.6};

  // Distance along a unit-z ray (the depth) to the first surface, +inf if none.
  double Cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Plane& wall : walls) {
      const double along = wall.normal.dot(direction);
      if (std::abs(along) < 1e-12) continue;
      const double t = (wall.offset - wall.normal.dot(origin)) / along;
      if (t > 1e-9) nearest = std::min(nearest, t);
    }
    // Slab test for the box.
    double enter = 0.0, leave = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
      if (std::abs(direction[axis]) < 1e-12) {
        if (origin[axis] < box_min[axis] || origin[axis] > box_max[axis]) leave = -1.0;
        continue;
      }
      double t0 = (box_min[axis] - origin[axis]) / direction[axis];
      double t1 = (box_max[axis] - origin[axis]) / direction[axis];
      if (t0 > t1) std::swap(t0, t1);
      enter = std::max(enter, t0);
      leave = std::min(leave, t1);
    }
    if (enter <= leave && enter > 1e-9) nearest = std::min(nearest, enter);
    return nearest;
  }
};

// The depth image of `room` seen from T_world_cam by `camera` (distortion included: raw pixel
// -> undistorted ray).
cv::Mat RenderDepth(const Room& room, const PinholeCamera& camera, const Pose& T_world_cam) {
  cv::Mat depth(camera.height(), camera.width(), CV_32FC1);
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Eigen::Vector2d pixel = camera.Undistort(Eigen::Vector2d(u, v));
      const Eigen::Vector3d ray_cam((pixel.x() - camera.cx()) / camera.fx(),
                                    (pixel.y() - camera.cy()) / camera.fy(), 1.0);
      const double t =
          room.Cast(T_world_cam.translation(), T_world_cam.linear() * ray_cam);  // depth: z = 1
      depth.at<float>(v, u) = std::isfinite(t) ? static_cast<float>(t) : 0.0f;
    }
  }
  return depth;
}

// A camera at `centre` looking along +z of the world, turned by `yaw` and `pitch` (radians).
Pose CameraAt(const Eigen::Vector3d& centre, double yaw, double pitch) {
  const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
  return MakePose(rotation, centre);
}

TEST(DenseDepthSampler, FrontoParallelPlaneGivesBlockCentresAndFacingNormals) {
  const PinholeCamera camera = TestCamera();
  const DenseDepthSampler sampler(camera, 2, DepthNoiseModel{});
  EXPECT_EQ(sampler.width(), 160);
  EXPECT_EQ(sampler.height(), 120);
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(2.0f));
  // A step to 3 m on the right half: the blocks beside it have no normal, and a block split
  // evenly by it (columns 316..319 with the step at column 318) has no point.
  depth.colRange(318, 640).setTo(3.0f);
  DenseDepthLevel level = sampler.Sample(depth);
  sampler.AddNormals(&level);
  // Level pixel (10, 20) is the centre of level-0 pixels 40..43 x 80..83: (41.5, 81.5).
  const Eigen::Vector3f& point = level.points[20 * 160 + 10];
  EXPECT_NEAR(point.z(), 2.0f, 1e-6f);
  EXPECT_NEAR(point.x(), (41.5 - 319.5) / 525.0 * 2.0, 1e-5);
  EXPECT_NEAR(point.y(), (81.5 - 239.5) / 520.0 * 2.0, 1e-5);
  EXPECT_TRUE(level.normals[20 * 160 + 10].isApprox(Eigen::Vector3f(0, 0, -1), 1e-5f));
  EXPECT_FALSE(level.HasPoint(20 * 160 + 79));  // columns 316..319: two surfaces
  EXPECT_TRUE(level.HasPoint(20 * 160 + 78));
  EXPECT_TRUE(level.normals[20 * 160 + 78].isZero());  // its right neighbour is missing
  EXPECT_NEAR(level.points[20 * 160 + 100].z(), 3.0f, 1e-6f);
  // The border has no normal (no central difference there).
  EXPECT_TRUE(level.normals[20 * 160].isZero());

  // A block the step splits 3 : 1 takes the majority's depth.
  depth.setTo(2.0f);
  depth.colRange(319, 640).setTo(3.0f);
  level = sampler.Sample(depth);
  EXPECT_NEAR(level.points[20 * 160 + 79].z(), 2.0f, 1e-6f);
  // A flying pixel (a wild value in one of the 16) is left out of the average.
  depth.at<float>(81, 41) = 0.7f;
  level = sampler.Sample(depth);
  EXPECT_NEAR(level.points[20 * 160 + 10].z(), 2.0f, 1e-6f);

  // Missing depth: a block with fewer than half of its pixels valid has no point.
  depth.setTo(2.0f);
  depth(cv::Rect(40, 80, 4, 3)).setTo(0.0f);  // 12 of the 16 pixels of level pixel (10, 20)
  depth(cv::Rect(44, 80, 4, 2)).setTo(0.0f);  // 8 of the 16 of level pixel (11, 20)
  level = sampler.Sample(depth);
  EXPECT_FALSE(level.HasPoint(20 * 160 + 10));
  EXPECT_TRUE(level.HasPoint(20 * 160 + 11));
}

TEST(DenseDepthSampler, DistortedDepthIsResampledOntoTheUndistortedPinhole) {
  // A slanted plane seen through TUM fr1's distortion: the sampled points must lie on it, which
  // they do only if each undistorted pixel reads the right raw pixel.
  const PinholeCamera camera = TestCamera(Distortion{0.2624, -0.9531, -0.0054, 0.0026, 1.1633});
  Room room;
  room.walls = {{Eigen::Vector3d(0.3, 0.1, -1.0).normalized(), -3.0}};
  room.box_min = room.box_max = Eigen::Vector3d(100, 100, 100);
  const cv::Mat depth = RenderDepth(room, camera, Pose::Identity());
  const DenseDepthSampler sampler(camera, 2, DepthNoiseModel{});
  const DenseDepthLevel level = sampler.Sample(depth);
  int points = 0;
  double worst = 0.0;
  for (const Eigen::Vector3f& point : level.points) {
    if (!(point.z() > 0.0f)) continue;
    ++points;
    worst = std::max(
        worst, std::abs(room.walls[0].normal.dot(point.cast<double>()) - room.walls[0].offset));
  }
  EXPECT_GT(points, 160 * 120 * 9 / 10);
  // Nearest-neighbour lookup of a raw pixel up to 0.7 px away, and the block mean of a slanted
  // plane's depth: a few millimetres along its normal at 3-4 m.
  EXPECT_LT(worst, 4e-3);

  const DenseDepthSampler ignoring(TestCamera(), 2, DepthNoiseModel{});
  double worst_ignoring = 0.0;
  for (const Eigen::Vector3f& point : ignoring.Sample(depth).points) {
    if (!(point.z() > 0.0f)) continue;
    worst_ignoring =
        std::max(worst_ignoring,
                 std::abs(room.walls[0].normal.dot(point.cast<double>()) - room.walls[0].offset));
  }
  EXPECT_GT(worst_ignoring, 10.0 * worst);
}

TEST(DenseDepthSampler, RefusesBadInput) {
  EXPECT_THROW(DenseDepthSampler(TestCamera(), 7, DepthNoiseModel{}), Error);
  const DenseDepthSampler sampler(TestCamera(), 2, DepthNoiseModel{});
  EXPECT_THROW(sampler.Sample(cv::Mat(240, 320, CV_32FC1, cv::Scalar(1.0f))), Error);
  EXPECT_THROW(sampler.Sample(cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000))), Error);
  // An empty depth image (a frame without depth) gives a level without points.
  const DenseDepthLevel empty = sampler.Sample(cv::Mat());
  EXPECT_EQ(empty.points.size(), 160u * 120u);
  for (std::size_t i = 0; i < empty.points.size(); ++i) EXPECT_FALSE(empty.HasPoint(int(i)));
}

// The Jacobian Ceres uses (ambient times the manifold's PlusJacobian) against central
// differences of the residuals along the manifold.
TEST(DensePointToPlaneCost, TangentJacobianMatchesCentralDifferences) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<DenseCorrespondence> correspondences;
  for (int k = 0; k < 40; ++k) {
    DenseCorrespondence c;
    c.p_cam = Eigen::Vector3d(unit(random), unit(random), 2.5 + unit(random));
    c.n_world = Eigen::Vector3d(unit(random), unit(random), unit(random)).normalized();
    c.offset = unit(random);
    c.sqrt_weight = 100.0 + 400.0 * (unit(random) + 1.0);
    correspondences.push_back(c);
  }
  const DensePointToPlaneCost cost(correspondences);
  ASSERT_EQ(cost.num_residuals(), 40);
  const PoseManifold manifold;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Quaterniond rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
        kPi * unit(random), Eigen::Vector3d(unit(random), unit(random), 1.0).normalized()));
    const PoseParameters pose = ToPoseParameters(
        MakePose(rotation, Eigen::Vector3d(unit(random), unit(random), unit(random))));
    const double* parameters[1] = {pose.data()};
    Eigen::VectorXd residuals(40);
    Eigen::Matrix<double, 40, kPoseParameterSize, Eigen::RowMajor> ambient;
    double* jacobians[1] = {ambient.data()};
    ASSERT_TRUE(cost.Evaluate(parameters, residuals.data(), jacobians));
    // The residuals are the documented ones.
    for (int k = 0; k < 40; ++k) {
      EXPECT_NEAR(residuals[k], DenseResidual(correspondences[k], FromPoseParameters(pose)),
                  1e-9 * correspondences[k].sqrt_weight);
    }
    Eigen::Matrix<double, kPoseParameterSize, 6, Eigen::RowMajor> plus_jacobian;
    ASSERT_TRUE(manifold.PlusJacobian(pose.data(), plus_jacobian.data()));
    const Eigen::Matrix<double, 40, 6> tangent = ambient * plus_jacobian;
    Eigen::Matrix<double, 40, 6> numeric;
    constexpr double kStep = 1e-6;
    for (int axis = 0; axis < 6; ++axis) {
      Eigen::Matrix<double, 6, 1> delta = Eigen::Matrix<double, 6, 1>::Zero();
      PoseParameters moved;
      const double* moved_parameters[1] = {moved.data()};
      Eigen::VectorXd forward(40), backward(40);
      delta[axis] = kStep;
      ASSERT_TRUE(manifold.Plus(pose.data(), delta.data(), moved.data()));
      ASSERT_TRUE(cost.Evaluate(moved_parameters, forward.data(), nullptr));
      delta[axis] = -kStep;
      ASSERT_TRUE(manifold.Plus(pose.data(), delta.data(), moved.data()));
      ASSERT_TRUE(cost.Evaluate(moved_parameters, backward.data(), nullptr));
      numeric.col(axis) = (forward - backward) / (2.0 * kStep);
    }
    EXPECT_LT((tangent - numeric).norm() / numeric.norm(), 1e-6) << "trial " << trial;
  }
}

// A reference and a source view of the room, 6 cm and 4 degrees apart.
struct DepthPair {
  PinholeCamera camera = TestCamera();
  Room room;
  Pose T_world_reference = CameraAt(Eigen::Vector3d(0.3, -0.2, 0.0), 0.20, 0.10);
  Pose T_world_source = CameraAt(Eigen::Vector3d(0.34, -0.17, 0.03), 0.26, 0.08);
  DenseDepthSampler sampler{camera, 2, DepthNoiseModel{}};
  DenseDepthLevel reference;
  DenseDepthLevel source;

  // Source depth with the Kinect noise model's Gaussian noise and a fraction of outliers
  // (pixels replaced by a random depth 0.5 to 4 m: flying pixels, reflections).
  explicit DepthPair(double noise_scale = 0.0, double outlier_ratio = 0.0) {
    reference = sampler.Sample(RenderDepth(room, camera, T_world_reference));
    sampler.AddNormals(&reference);
    cv::Mat depth = RenderDepth(room, camera, T_world_source);
    std::mt19937 random(5);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const DepthNoiseModel noise;
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) {
        float& z = depth.at<float>(v, u);
        if (!(z > 0.0f)) continue;
        if (unit(random) < outlier_ratio) {
          z = static_cast<float>(0.5 + 3.5 * unit(random));
        } else {
          z += static_cast<float>(noise_scale * noise.Sigma(z) * normal(random));
        }
      }
    }
    source = sampler.Sample(depth);
  }

  DenseDepthTerm Term() const {
    DenseDepthTerm term;
    term.source = &source;
    term.reference = &reference;
    term.T_reference_world = T_world_reference.inverse();
    return term;
  }
};

TEST(AssociateDense, AtTheTruePoseEveryPlaneResidualIsNearZero) {
  const DepthPair pair;
  const DenseDepthTerm term = pair.Term();
  const Pose T_cam_world = pair.T_world_source.inverse();
  const std::vector<DenseCorrespondence> correspondences = AssociateDense(term, T_cam_world);
  // 80x60 source points, most of them seen by the reference with a normal.
  EXPECT_GT(correspondences.size(), 3500u);
  std::vector<double> residuals;
  double sum_squares = 0.0;
  for (const DenseCorrespondence& c : correspondences) {
    const double residual = std::abs(DenseResidual(c, T_cam_world)) / c.sqrt_weight;  // metres
    residuals.push_back(residual);
    sum_squares += residual * residual;
  }
  // On the planes, block averaging and nearest-pixel association leave sub-millimetre residuals;
  // the larger ones are at the room's creases and the box's edges, where a normal mixes planes.
  std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
  EXPECT_LT(residuals[residuals.size() / 2], 2e-4);
  EXPECT_LT(std::sqrt(sum_squares / correspondences.size()), 1.5e-3);

  // Moved 10 cm along the optical axis, the points of surfaces facing the camera are beyond the
  // 5 cm gate (those on walls parallel to the motion slide along them and stay).
  const Pose moved =
      MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.10)) * T_cam_world;
  const std::vector<DenseCorrespondence> gated = AssociateDense(term, moved);
  EXPECT_LT(gated.size(), correspondences.size() * 3 / 4);
  for (const DenseCorrespondence& c : gated) {
    EXPECT_LE(std::abs(DenseResidual(c, moved)) / c.sqrt_weight, 0.05 + 1e-6);
  }
}

// The pose recovered by the dense term alone: the feature observations are too few and too weak
// to matter (information 1e-8) and agree with the wrong initial pose, 1.1 cm and 0.4 degrees off
// (a feature pose is usually within millimetres; the association gate of 5 cm must hold the
// far wall's points, 5 m away, in the first round).
Pose RecoverWithDenseTerm(const DepthPair& pair, bool with_dense, PoseOptimizationResult* out) {
  const Pose T_cam_world_true = pair.T_world_source.inverse();
  const Pose initial =
      MakePose(
          Eigen::AngleAxisd(0.007, Eigen::Vector3d(0.3, 1.0, -0.2).normalized()).toRotationMatrix(),
          Eigen::Vector3d(0.006, -0.005, 0.007)) *
      T_cam_world_true;
  const RgbdIntrinsics intrinsics{525.0, 520.0, 319.5, 239.5, 40.0};
  std::vector<PoseObservation> observations;
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d p_cam(0.3 * (k - 2.5), 0.2 * (k % 3 - 1), 2.0 + 0.3 * k);
    PoseObservation observation;
    observation.p_world = initial.inverse() * p_cam;
    observation.pixel = Eigen::Vector2d(525.0 * p_cam.x() / p_cam.z() + 319.5,
                                        520.0 * p_cam.y() / p_cam.z() + 239.5);
    observation.information = 1e-8;
    observations.push_back(observation);
  }
  Pose T_cam_world = initial;
  const DenseDepthTerm term = pair.Term();
  *out = OptimizePose(intrinsics, &observations, &T_cam_world, {}, with_dense ? &term : nullptr);
  return T_cam_world;
}

void ExpectRecovered(const DepthPair& pair, double max_translation, double max_degrees) {
  PoseOptimizationResult result;
  const Pose recovered = RecoverWithDenseTerm(pair, true, &result);
  const Pose error = recovered * pair.T_world_source;
  EXPECT_LT(error.translation().norm(), max_translation);
  EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle() * 180.0 / kPi, max_degrees);
  EXPECT_GT(result.dense_correspondences, 3000);

  // Without the term the pose stays where the (weak, wrong) features put it.
  const Pose without = RecoverWithDenseTerm(pair, false, &result);
  EXPECT_GT((without * pair.T_world_source).translation().norm(), 0.008);
  EXPECT_EQ(result.dense_correspondences, 0);
}

TEST(DenseDepthTerm, RecoversThePoseFromAnExactDepthPair) {
  ExpectRecovered(DepthPair(), 3e-4, 0.02);
}

TEST(DenseDepthTerm, RecoversThePoseFromNoisyDepthWithOutliers) {
  // The noise model's sigma (2-15 mm over these 1-5 m), and 10 % of the pixels wild.
  ExpectRecovered(DepthPair(/*noise_scale=*/1.0, /*outlier_ratio=*/0.10), 2e-3, 0.1);
}

TEST(DenseDepthOptions, RefusesBadValues) {
  DenseDepthOptions options;
  EXPECT_NO_THROW(options.Check());
  options.weight = 0.0;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.level = 9;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.noise.constant = -1.0;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace rgbds::slam

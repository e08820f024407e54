#pragma once

// Synthetic cameras and projections shared by the optimisation tests.

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "rgbds/core/pose.h"
#include "rgbds/slam/optim/rgbd_observation.h"

namespace rgbds::slam::testing {

// A camera at `centre` looking at the world origin, its x axis horizontal (world-to-camera).
inline Pose LookAtOrigin(const Eigen::Vector3d& centre) {
  const Eigen::Vector3d z_axis = -centre.normalized();
  const Eigen::Vector3d x_axis = z_axis.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d y_axis = z_axis.cross(x_axis);
  Eigen::Matrix3d R_world_cam;
  R_world_cam << x_axis, y_axis, z_axis;
  return MakePose(R_world_cam, centre).inverse();
}

// Relative Frobenius distance, with a floor so that all-zero blocks compare absolutely.
template <typename A, typename B>
double RelativeError(const A& actual, const B& expected) {
  return (actual - expected).norm() / std::max(expected.norm(), 1e-12);
}

constexpr int kImageWidth = 640;
constexpr int kImageHeight = 480;

// TUM-like RGB-D intrinsics (ORB-SLAM's bf = 40 for the Kinect's 8 cm virtual baseline).
inline RgbdIntrinsics TestIntrinsics() {
  RgbdIntrinsics intrinsics;
  intrinsics.fx = 525.0;
  intrinsics.fy = 520.0;
  intrinsics.cx = 319.5;
  intrinsics.cy = 239.5;
  intrinsics.bf = 40.0;
  return intrinsics;
}

inline Eigen::Vector3d Project(const RgbdIntrinsics& intrinsics, const Eigen::Vector3d& p_cam) {
  const double u = intrinsics.fx * p_cam.x() / p_cam.z() + intrinsics.cx;
  const double v = intrinsics.fy * p_cam.y() / p_cam.z() + intrinsics.cy;
  return {u, v, u - intrinsics.bf / p_cam.z()};
}

inline bool InImage(const Eigen::Vector3d& projection) {
  return projection.x() >= 0.0 && projection.x() < kImageWidth && projection.y() >= 0.0 &&
         projection.y() < kImageHeight;
}

inline Eigen::Quaterniond RandomRotation(std::mt19937& random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  return Eigen::Quaterniond(normal(random), normal(random), normal(random), normal(random))
      .normalized();
}

// A rotation by `angle_rad` about a random axis, composed with a translation of `distance` in a
// random direction (applied on the left: T_cam_world <- delta * T_cam_world).
inline Pose Perturb(const Pose& T_cam_world, double distance, double angle_rad,
                    std::mt19937& random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d axis =
      Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  const Eigen::Vector3d direction =
      Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  Pose delta =
      MakePose(Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix(), distance * direction);
  return delta * T_cam_world;
}

inline double RotationErrorDeg(const Pose& a, const Pose& b) {
  const Eigen::AngleAxisd error(a.linear() * b.linear().transpose());
  return std::abs(error.angle()) * 180.0 / 3.14159265358979323846;
}

// Translation error between the camera centres.
inline double CentreError(const Pose& a, const Pose& b) {
  return (a.inverse().translation() - b.inverse().translation()).norm();
}

}  // namespace rgbds::slam::testing

#include "camera_path.h"

#include <cmath>

#include "rgbds/core/units.h"

namespace rgbds::synth {
namespace {

// Radius of an ellipse with semi-axes a (along x) and b (along y) in the direction `angle`.
double EllipseRadius(double a, double b, double angle) {
  const double c = b * std::cos(angle);
  const double s = a * std::sin(angle);
  return a * b / std::sqrt(c * c + s * s);
}

}  // namespace

Pose CameraPathPose(double phase) {
  // The loop is parameterised by its polar angle around the room centre, so the inward-looking
  // yaw turns at a constant rate (one turn per loop) and the position speed follows the ellipse.
  const double angle = 2.0 * kPi * phase;
  const double radius = EllipseRadius(1.45, 1.05, angle) + 0.08 * std::sin(3.0 * angle + 0.7);
  const double height = 1.45 + 0.12 * std::sin(2.0 * angle + 1.0) + 0.04 * std::sin(5.0 * angle);
  const Eigen::Vector3d position(radius * std::cos(angle), radius * std::sin(angle), height);

  // Looking towards the room centre, swinging left and right, and down at the table.
  const double yaw = angle + kPi + 14.0 * kRadiansPerDegree * std::sin(2.0 * angle + 0.3);
  const double pitch =
      -15.0 * kRadiansPerDegree + 7.0 * kRadiansPerDegree * std::sin(3.0 * angle + 1.1);
  const double roll = 5.0 * kRadiansPerDegree * std::sin(3.0 * angle + 2.0) +
                      2.0 * kRadiansPerDegree * std::sin(5.0 * angle);

  const Eigen::Vector3d forward(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                                std::sin(pitch));
  const Eigen::Vector3d up_world = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d right = forward.cross(up_world).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R_world_level;  // columns: camera x, y, z axes before the roll
  R_world_level.col(0) = right;
  R_world_level.col(1) = down;
  R_world_level.col(2) = forward;
  const Eigen::Matrix3d R_level_cam =
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return MakePose(R_world_level * R_level_cam, position);
}

}  // namespace rgbds::synth

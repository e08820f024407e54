#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rgbds {

// Rigid transforms are Eigen::Isometry3d; names carry the frames: T_world_cam maps p_cam to
// p_world.
using Pose = Eigen::Isometry3d;

// Builds a pose from a rotation matrix and a translation.
Pose MakePose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

// Builds a pose from a unit quaternion (any norm is normalised) and a translation.
Pose MakePose(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);

// True when every entry is finite, the rotation block is orthonormal with determinant +1 to
// `tolerance`, and the last row is (0 0 0 1).
bool IsValidRigidTransform(const Eigen::Matrix4d& matrix, double tolerance = 1e-4);

// How far a matrix is from a rigid transform: the largest deviation of its last row from
// (0 0 0 1) and of R^T R from the identity; infinity when an entry is not finite or det R <= 0.
// IsValidRigidTransform(m, tol) is RigidTransformError(m) <= tol.
double RigidTransformError(const Eigen::Matrix4d& matrix);

// The pose with its rotation made orthonormal again (through a unit quaternion; a no-op to
// round-off on a rigid pose). Isometry3d::inverse() transposes the rotation, so a composition
// like T_a_b * T_b.inverse() * T_b doubles a rotation's non-orthonormality: poses stored from
// such compositions (a frame relative to its keyframe, a new keyframe's pose, the motion model)
// are renormalised, or the error compounds from keyframe to keyframe.
Pose Renormalised(const Pose& pose);

// Returns the nearest rotation (in the Frobenius sense) to a nearly orthonormal matrix, e.g. one
// read from a text file with 6 significant digits.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& matrix);

}  // namespace rgbds

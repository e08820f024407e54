#pragma once

#include <filesystem>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/io/trajectory_io.h"
#include "text_lines.h"

// Pose parsing shared by the trajectory readers and the dataset readers, which need the line
// numbers for their own checks (sorted timestamps).
namespace rgbds::io_internal {

// Tolerance on R^T R - I and on the last row (0 0 0 1) of a matrix read from text: the files
// hold 6 to 18 significant digits, so 1e-3 accepts every real file and rejects wrong data.
inline constexpr double kRigidTolerance = 1e-3;

// Checks that `matrix` (from `path`, `line`; line 0 = the whole file) is finite and rigid, and
// returns it with its rotation re-orthonormalised. Throws rgbds::Error otherwise.
Pose RigidPoseFromMatrix(const Eigen::Matrix4d& matrix, const std::filesystem::path& path,
                         int line);

// One TUM line `timestamp tx ty tz qx qy qz qw`. Throws rgbds::Error naming the file and line for
// a wrong field count, a non-number, a non-finite value or a quaternion norm off 1 by > 1e-3.
StampedPose ParseTumPose(const TextLine& line, const std::filesystem::path& path);

}  // namespace rgbds::io_internal

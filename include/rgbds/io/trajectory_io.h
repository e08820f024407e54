#pragma once

#include <filesystem>
#include <vector>

#include "rgbds/core/pose.h"

namespace rgbds {

// A timestamped camera pose, T_world_cam (camera-to-world, the TUM convention).
struct StampedPose {
  double timestamp = 0.0;
  Pose T_world_cam = Pose::Identity();
};

using Trajectory = std::vector<StampedPose>;

// TUM format: `timestamp tx ty tz qx qy qz qw` per line, '#' comments, camera-to-world.
// Throws rgbds::Error naming the file and line for a malformed line, a non-finite value or a
// quaternion whose norm is not within 1e-3 of 1 after the 4-decimal rounding TUM files use
// (the quaternion is normalised on reading).
Trajectory ReadTumTrajectory(const std::filesystem::path& path);
// Writes a '#' header line, then timestamps with 6 decimals (as TUM's own files) and pose values
// in the shortest form that reads back to the same double; the quaternion is normalised with
// qw >= 0. TUM's tools and evo read the result. Throws rgbds::Error for an unwritable file or a
// non-finite pose.
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory);

// One row-major 4x4 matrix (16 numbers) per line (NICE-SLAM traj.txt, Semantic-NeRF traj_w_c.txt).
// Blank and '#' lines are skipped; timestamps are the pose index divided by `fps`. The rotation is
// re-orthonormalised; a matrix that is non-finite or not a rigid transform (tolerance 1e-3) is an
// error naming the file and line.
Trajectory ReadMatrixTrajectory(const std::filesystem::path& path, double fps = 30.0);

// A single 4x4 matrix in a text file (ScanNet pose/<i>.txt, 7-Scenes frame-XXXXXX.pose.txt).
// Returns false (no ground truth) when any entry is non-finite, as ScanNet's `-inf` poses are;
// throws rgbds::Error for a malformed file or a finite matrix that is not a rigid transform.
bool ReadMatrixPose(const std::filesystem::path& path, Pose* T_world_cam);

}  // namespace rgbds

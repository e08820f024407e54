#include "rgbds/io/trajectory_io.h"

#include <cmath>
#include <cstdio>
#include <memory>

#include <fmt/format.h>

#include "pose_parsing.h"
#include "rgbds/core/error.h"
#include "text_lines.h"

namespace rgbds {
namespace io_internal {

Pose RigidPoseFromMatrix(const Eigen::Matrix4d& matrix, const std::filesystem::path& path,
                         int line) {
  const std::string where = line > 0 ? fmt::format("{}:{}", path.string(), line) : path.string();
  RGBDS_CHECK(matrix.allFinite(), "{}: pose has non-finite entries, expected a finite 4x4 matrix",
              where);
  if (!IsValidRigidTransform(matrix, kRigidTolerance)) {
    const Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
    const double orthonormality_error =
        (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    ThrowError(
        "{}: pose is not a rigid transform (|R^T R - I| = {:.3g}, det R = {:.6g}, last row {} {} "
        "{} {}), expected an orthonormal rotation (tolerance {}) and last row 0 0 0 1",
        where, orthonormality_error, rotation.determinant(), matrix(3, 0), matrix(3, 1),
        matrix(3, 2), matrix(3, 3), kRigidTolerance);
  }
  return MakePose(NearestRotation(matrix.topLeftCorner<3, 3>()),
                  Eigen::Vector3d(matrix.topRightCorner<3, 1>()));
}

StampedPose ParseTumPose(const TextLine& line, const std::filesystem::path& path) {
  RGBDS_CHECK(line.fields.size() == 8,
              "{}:{}: found {} fields, expected 8 (timestamp tx ty tz qx qy qz qw)", path.string(),
              line.number, line.fields.size());
  double values[8];
  for (int i = 0; i < 8; ++i) {
    values[i] = ParseNumber(line.fields[i], path, line.number,
                            i == 0 ? "a timestamp in seconds" : "a pose value");
    RGBDS_CHECK(std::isfinite(values[i]), "{}:{}: '{}' is not finite, expected a finite {}",
                path.string(), line.number, line.fields[i], i == 0 ? "timestamp" : "pose value");
  }
  const Eigen::Quaterniond rotation(values[7], values[4], values[5], values[6]);
  RGBDS_CHECK(std::abs(rotation.norm() - 1.0) <= 1e-3,
              "{}:{}: quaternion (qx qy qz qw) = ({} {} {} {}) has norm {:.6g}, expected a unit "
              "quaternion (tolerance 1e-3)",
              path.string(), line.number, values[4], values[5], values[6], values[7],
              rotation.norm());
  StampedPose stamped;
  stamped.timestamp = values[0];
  stamped.T_world_cam = MakePose(rotation, Eigen::Vector3d(values[1], values[2], values[3]));
  return stamped;
}

}  // namespace io_internal

Trajectory ReadTumTrajectory(const std::filesystem::path& path) {
  Trajectory trajectory;
  for (const io_internal::TextLine& line : io_internal::ReadTextLines(path, "TUM trajectory")) {
    trajectory.push_back(io_internal::ParseTumPose(line, path));
  }
  return trajectory;
}

void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& trajectory) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "w"), &std::fclose);
  RGBDS_CHECK(file != nullptr, "cannot write trajectory {} (cannot open the file for writing)",
              path.string());
  fmt::print(file.get(), "# timestamp tx ty tz qx qy qz qw\n");
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const StampedPose& stamped = trajectory[i];
    const Eigen::Vector3d translation = stamped.T_world_cam.translation();
    Eigen::Quaterniond rotation(stamped.T_world_cam.rotation());
    rotation.normalize();
    // q and -q are the same rotation; qw >= 0 makes files comparable line by line.
    if (rotation.w() < 0.0) rotation.coeffs() = -rotation.coeffs();
    RGBDS_CHECK(std::isfinite(stamped.timestamp) && translation.allFinite() &&
                    rotation.coeffs().allFinite(),
                "cannot write trajectory {}: pose {} (timestamp {}) is not finite", path.string(),
                i, stamped.timestamp);
    // Timestamps with 6 decimals as in TUM's own files; pose values in the shortest form that
    // reads back to the same double.
    fmt::print(file.get(), "{:.6f} {} {} {} {} {} {} {}\n", stamped.timestamp, translation.x(),
               translation.y(), translation.z(), rotation.x(), rotation.y(), rotation.z(),
               rotation.w());
  }
  RGBDS_CHECK(std::fflush(file.get()) == 0 && !std::ferror(file.get()),
              "cannot write trajectory {} (write error)", path.string());
}

Trajectory ReadMatrixTrajectory(const std::filesystem::path& path, double fps) {
  RGBDS_CHECK(std::isfinite(fps) && fps > 0.0, "reading {}: frame rate {} must be positive",
              path.string(), fps);
  Trajectory trajectory;
  for (const io_internal::TextLine& line :
       io_internal::ReadTextLines(path, "pose file (one row-major 4x4 matrix per line)")) {
    StampedPose stamped;
    stamped.timestamp = static_cast<double>(trajectory.size()) / fps;
    stamped.T_world_cam = io_internal::RigidPoseFromMatrix(
        io_internal::ParseMatrix4(line.fields, path, line.number), path, line.number);
    trajectory.push_back(stamped);
  }
  return trajectory;
}

bool ReadMatrixPose(const std::filesystem::path& path, Pose* T_world_cam) {
  const Eigen::Matrix4d matrix = io_internal::ReadMatrix4File(path, "pose file (a 4x4 matrix)");
  if (!matrix.allFinite()) return false;
  *T_world_cam = io_internal::RigidPoseFromMatrix(matrix, path, 0);
  return true;
}

}  // namespace rgbds

#include "rgbds/slam/triangulation.h"

#include <cmath>
#include <limits>

#include <Eigen/SVD>

namespace rgbds::slam {
namespace {

Eigen::Vector2d Normalised(const KeyFrame& keyframe, std::size_t index) {
  const RgbdIntrinsics& k = keyframe.calibration->intrinsics;
  const Eigen::Vector2f& pixel = keyframe.features->undistorted[index];
  return {(pixel.x() - k.cx) / k.fx, (pixel.y() - k.cy) / k.fy};
}

// Cosine of the parallax angle a keypoint's depth gives over the virtual stereo baseline (2 when
// it has no depth: never preferred).
double DepthParallaxCos(const KeyFrame& keyframe, std::size_t index, double baseline) {
  if (!keyframe.features->HasDepth(index)) return 2.0;
  return std::cos(2.0 * std::atan2(0.5 * baseline, keyframe.features->depth[index]));
}

}  // namespace

std::optional<Eigen::Vector3d> TriangulateLinear(const Pose& T_cam_world_a,
                                                 const Eigen::Vector2d& normalised_a,
                                                 const Pose& T_cam_world_b,
                                                 const Eigen::Vector2d& normalised_b) {
  const Eigen::Matrix<double, 3, 4> P_a = T_cam_world_a.matrix().topRows<3>();
  const Eigen::Matrix<double, 3, 4> P_b = T_cam_world_b.matrix().topRows<3>();
  Eigen::Matrix4d A;
  A.row(0) = normalised_a.x() * P_a.row(2) - P_a.row(0);
  A.row(1) = normalised_a.y() * P_a.row(2) - P_a.row(1);
  A.row(2) = normalised_b.x() * P_b.row(2) - P_b.row(0);
  A.row(3) = normalised_b.y() * P_b.row(2) - P_b.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d homogeneous = svd.matrixV().col(3);
  if (std::abs(homogeneous.w()) < 1e-12) return std::nullopt;
  const Eigen::Vector3d point = homogeneous.head<3>() / homogeneous.w();
  if (!point.allFinite()) return std::nullopt;
  return point;
}

std::optional<Eigen::Vector3d> TriangulateRgbdPair(const KeyFrame& a, std::size_t index_a,
                                                   const KeyFrame& b, std::size_t index_b,
                                                   double baseline) {
  const Eigen::Vector2d normalised_a = Normalised(a, index_a);
  const Eigen::Vector2d normalised_b = Normalised(b, index_b);
  const Eigen::Vector3d ray_a = a.T_cam_world.rotation().transpose() * normalised_a.homogeneous();
  const Eigen::Vector3d ray_b = b.T_cam_world.rotation().transpose() * normalised_b.homogeneous();
  const double rays_cos = ray_a.dot(ray_b) / (ray_a.norm() * ray_b.norm());
  const double depth_cos_a = DepthParallaxCos(a, index_a, baseline);
  const double depth_cos_b = DepthParallaxCos(b, index_b, baseline);
  const double depth_cos = std::min(depth_cos_a, depth_cos_b);

  std::optional<Eigen::Vector3d> p_world;
  const bool any_depth = depth_cos_a <= 1.0 || depth_cos_b <= 1.0;
  if (rays_cos < depth_cos && rays_cos > 0.0 && (any_depth || rays_cos < 0.9998)) {
    p_world = TriangulateLinear(a.T_cam_world, normalised_a, b.T_cam_world, normalised_b);
  } else if (depth_cos_a < depth_cos_b) {
    p_world = a.T_world_cam() * a.features->PointInCamera(index_a, a.calibration->camera);
  } else if (depth_cos_b < depth_cos_a) {
    p_world = b.T_world_cam() * b.features->PointInCamera(index_b, b.calibration->camera);
  }
  if (!p_world) return std::nullopt;
  if ((a.T_cam_world * *p_world).z() <= 0.0 || (b.T_cam_world * *p_world).z() <= 0.0) {
    return std::nullopt;
  }
  return p_world;
}

}  // namespace rgbds::slam

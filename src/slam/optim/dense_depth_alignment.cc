#include "rgbds/slam/optim/dense_depth_alignment.h"

#include <cmath>

#include "rgbds/core/error.h"

namespace rgbds::slam {

void DepthNoiseModel::Check() const {
  RGBDS_CHECK(std::isfinite(constant) && constant > 0.0 && std::isfinite(quadratic) &&
                  quadratic >= 0.0 && std::isfinite(offset),
              "depth noise model: sigma(z) = {} + {} (z - {})^2, expected a constant > 0 and a "
              "quadratic term >= 0",
              constant, quadratic, offset);
}

void DenseDepthOptions::Check() const {
  RGBDS_CHECK(level >= 0 && level <= 5, "Tracking.denseLevel is {}, expected 0..5", level);
  RGBDS_CHECK(std::isfinite(weight) && weight > 0.0,
              "Tracking.denseWeight is {}, expected finite and > 0", weight);
  RGBDS_CHECK(std::isfinite(max_distance) && max_distance > 0.0,
              "dense depth term: max_distance is {} m, expected > 0", max_distance);
  RGBDS_CHECK(source_stride >= 1, "dense depth term: source_stride is {}, expected >= 1",
              source_stride);
  RGBDS_CHECK(std::isfinite(huber) && huber > 0.0, "dense depth term: huber is {}, expected > 0",
              huber);
  RGBDS_CHECK(min_correspondences >= 6,
              "dense depth term: min_correspondences is {}, expected at least 6 (the pose's "
              "degrees of freedom)",
              min_correspondences);
  noise.Check();
}

std::vector<DenseCorrespondence> AssociateDense(const DenseDepthTerm& term,
                                                const Pose& T_cam_world) {
  RGBDS_CHECK(term.source != nullptr && term.reference != nullptr,
              "dense depth term: the source and reference levels must not be null");
  const DenseDepthLevel& source = *term.source;
  const DenseDepthLevel& reference = *term.reference;
  RGBDS_CHECK(
      reference.normals.size() == reference.points.size() &&
          reference.points.size() == static_cast<std::size_t>(reference.width) * reference.height,
      "dense depth term: the reference level holds {} points and {} normals, expected "
      "{}x{}",
      reference.points.size(), reference.normals.size(), reference.width, reference.height);
  const Pose T_reference_cam = term.T_reference_world * T_cam_world.inverse();
  const Eigen::Matrix3f R = T_reference_cam.linear().cast<float>();
  const Eigen::Vector3f t = T_reference_cam.translation().cast<float>();
  const Pose T_world_reference = term.T_reference_world.inverse();
  const Eigen::Matrix3d R_world_reference = T_world_reference.linear();
  const DenseDepthOptions& options = term.options;
  const float gate2 = static_cast<float>(options.max_distance * options.max_distance);

  const int stride = options.source_stride;
  std::vector<DenseCorrespondence> correspondences;
  correspondences.reserve(source.points.size() / static_cast<std::size_t>(stride * stride));
  for (int source_row = stride / 2; source_row < source.height; source_row += stride) {
    for (int source_column = stride / 2; source_column < source.width; source_column += stride) {
      const Eigen::Vector3f& p_cam =
          source.points[static_cast<std::size_t>(source_row) * source.width + source_column];
      if (!(p_cam.z() > 0.0f)) continue;
      const Eigen::Vector3f p_reference = R * p_cam + t;
      if (!(p_reference.z() > 0.0f)) continue;
      const double inverse_z = 1.0 / p_reference.z();
      const double u = reference.fx * p_reference.x() * inverse_z + reference.cx;
      const double v = reference.fy * p_reference.y() * inverse_z + reference.cy;
      const int column = static_cast<int>(std::lround(u));
      const int row = static_cast<int>(std::lround(v));
      if (column < 0 || row < 0 || column >= reference.width || row >= reference.height) continue;
      const std::size_t index = static_cast<std::size_t>(row) * reference.width + column;
      const Eigen::Vector3f& q = reference.points[index];
      const Eigen::Vector3f& n = reference.normals[index];
      if (!(q.z() > 0.0f) || n.isZero()) continue;
      const Eigen::Vector3f difference = p_reference - q;
      if (!(difference.squaredNorm() <= gate2)) continue;
      const double sigma = options.noise.Sigma(q.z());
      const double whitened = std::abs(n.dot(difference)) / sigma;
      const double robust = whitened <= options.huber ? 1.0 : options.huber / whitened;
      DenseCorrespondence correspondence;
      correspondence.p_cam = p_cam.cast<double>();
      correspondence.n_world = R_world_reference * n.cast<double>();
      correspondence.offset = correspondence.n_world.dot(T_world_reference * q.cast<double>());
      correspondence.sqrt_weight = std::sqrt(options.weight * robust) / sigma;
      correspondences.push_back(correspondence);
    }
  }
  return correspondences;
}

double DenseResidual(const DenseCorrespondence& correspondence, const Pose& T_cam_world) {
  const Eigen::Vector3d p_world = T_cam_world.inverse() * correspondence.p_cam;
  return correspondence.sqrt_weight * (correspondence.n_world.dot(p_world) - correspondence.offset);
}

}  // namespace rgbds::slam

#include "rgbds/slam/dense_depth_sampler.h"

#include <algorithm>
#include <cmath>

#include "rgbds/core/error.h"

namespace rgbds::slam {

DenseDepthSampler::DenseDepthSampler(const PinholeCamera& camera, int level,
                                     const DepthNoiseModel& noise)
    : camera_(camera), noise_(noise) {
  RGBDS_CHECK(level >= 0 && level <= 5, "dense depth sampler: level is {}, expected 0..5", level);
  noise.Check();
  factor_ = 1 << level;
  width_ = camera.width() / factor_;
  height_ = camera.height() / factor_;
  RGBDS_CHECK(width_ >= 8 && height_ >= 8,
              "dense depth sampler: level {} of a {}x{} camera is {}x{}, expected at least 8x8 "
              "(use a lower Tracking.denseLevel)",
              level, camera.width(), camera.height(), width_, height_);
  // The level pixel (i, j) is the centre of its block, i * f + (f - 1) / 2 at level 0.
  const double half = 0.5 * (factor_ - 1);
  fx_ = camera.fx() / factor_;
  fy_ = camera.fy() / factor_;
  cx_ = (camera.cx() - half) / factor_;
  cy_ = (camera.cy() - half) / factor_;

  const int block = factor_ * factor_;
  sources_.assign(static_cast<std::size_t>(width_) * height_ * block, -1);
  const bool distorted = !camera.distortion().IsZero();
  for (int j = 0; j < height_; ++j) {
    for (int i = 0; i < width_; ++i) {
      std::int32_t* sources = &sources_[(static_cast<std::size_t>(j) * width_ + i) * block];
      for (int b = 0; b < factor_; ++b) {
        for (int a = 0; a < factor_; ++a) {
          const int u = i * factor_ + a, v = j * factor_ + b;
          int raw_u = u, raw_v = v;
          if (distorted) {
            const Eigen::Vector2d raw = camera.Distort(Eigen::Vector2d(u, v));
            raw_u = static_cast<int>(std::lround(raw.x()));
            raw_v = static_cast<int>(std::lround(raw.y()));
          }
          if (raw_u < 0 || raw_v < 0 || raw_u >= camera.width() || raw_v >= camera.height()) {
            continue;
          }
          sources[b * factor_ + a] = raw_v * camera.width() + raw_u;
        }
      }
    }
  }
}

DenseDepthLevel DenseDepthSampler::Sample(const cv::Mat& depth) const {
  DenseDepthLevel level;
  level.width = width_;
  level.height = height_;
  level.fx = fx_;
  level.fy = fy_;
  level.cx = cx_;
  level.cy = cy_;
  level.points.assign(static_cast<std::size_t>(width_) * height_, Eigen::Vector3f::Zero());
  if (depth.empty()) return level;
  RGBDS_CHECK(depth.type() == CV_32FC1 && depth.cols == camera_.width() &&
                  depth.rows == camera_.height() && depth.isContinuous(),
              "dense depth sampler: depth image is {}x{} (type {}), expected {}x{} CV_32FC1",
              depth.cols, depth.rows, depth.type(), camera_.width(), camera_.height());
  const float* values = depth.ptr<float>();
  const int block = factor_ * factor_;
  std::vector<float> valid(static_cast<std::size_t>(block));
  for (int j = 0; j < height_; ++j) {
    for (int i = 0; i < width_; ++i) {
      const std::size_t index = static_cast<std::size_t>(j) * width_ + i;
      const std::int32_t* sources = &sources_[index * block];
      int count = 0;
      for (int s = 0; s < block; ++s) {
        if (sources[s] < 0) continue;
        const float z = values[sources[s]];
        if (z > 0.0f && std::isfinite(z)) valid[static_cast<std::size_t>(count++)] = z;
      }
      if (2 * count < block || count == 0) continue;
      std::nth_element(valid.begin(), valid.begin() + count / 2, valid.begin() + count);
      const float median = valid[static_cast<std::size_t>(count / 2)];
      // The mean of the values near the median: flying pixels and the minority side of a depth
      // discontinuity are left out; a block without a majority surface has no point.
      // (count >= block / 2 was checked above.)
      const float window = 3.0f * static_cast<float>(noise_.Sigma(median));
      float sum = 0.0f;
      int inliers = 0;
      for (int s = 0; s < count; ++s) {
        const float value = valid[static_cast<std::size_t>(s)];
        if (std::abs(value - median) > window) continue;
        sum += value;
        ++inliers;
      }
      if (2 * inliers <= count) continue;
      const float z = sum / static_cast<float>(inliers);
      level.points[index] = Eigen::Vector3f(static_cast<float>((i - cx_) / fx_) * z,
                                            static_cast<float>((j - cy_) / fy_) * z, z);
    }
  }
  return level;
}

void DenseDepthSampler::AddNormals(DenseDepthLevel* level) const {
  RGBDS_CHECK(level != nullptr && level->width == width_ && level->height == height_ &&
                  level->points.size() == static_cast<std::size_t>(width_) * height_,
              "dense depth sampler: AddNormals needs a {}x{} level made by Sample()", width_,
              height_);
  level->normals.assign(level->points.size(), Eigen::Vector3f::Zero());
  const std::vector<Eigen::Vector3f>& points = level->points;
  for (int j = 1; j + 1 < height_; ++j) {
    for (int i = 1; i + 1 < width_; ++i) {
      const std::size_t index = static_cast<std::size_t>(j) * width_ + i;
      const Eigen::Vector3f& centre = points[index];
      if (!(centre.z() > 0.0f)) continue;
      const Eigen::Vector3f& left = points[index - 1];
      const Eigen::Vector3f& right = points[index + 1];
      const Eigen::Vector3f& up = points[index - width_];
      const Eigen::Vector3f& down = points[index + width_];
      // A neighbour more than 10 % of the depth away is across an occlusion boundary: the
      // difference would span two surfaces.
      const float jump = 0.1f * centre.z();
      bool usable = true;
      for (const Eigen::Vector3f* neighbour : {&left, &right, &up, &down}) {
        usable = usable && neighbour->z() > 0.0f && std::abs(neighbour->z() - centre.z()) <= jump;
      }
      if (!usable) continue;
      Eigen::Vector3f normal = (right - left).cross(down - up);
      const float norm = normal.norm();
      if (!(norm > 0.0f)) continue;
      normal /= norm;
      if (normal.dot(centre) > 0.0f) normal = -normal;
      // Grazing surfaces (under ~10 degrees to the ray) give unreliable planes.
      if (-normal.dot(centre) < 0.17f * centre.norm()) continue;
      level->normals[index] = normal;
    }
  }
}

}  // namespace rgbds::slam

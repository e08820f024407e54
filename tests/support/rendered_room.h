#pragma once

// A scene that needs no files: Gaussians on the walls, floor and ceiling of a room (a textured
// colour pattern, one semantic colour per surface), and keyframes rendered from it with the CPU
// rasterizer along a short camera path. The CUDA tests and the CUDA benchmark use it, so that they
// link neither image codecs nor dataset readers (the GPU check carries its libraries to a machine
// that has none, tools/gpu_bundle.sh).

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/image_pyramid.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::test {

// Gaussians on the six faces of a 4 x 3 x 5 m box centred at (0, 0, 2.5) except the face behind
// the cameras (z < 0), `count` in all, radius 1-3 cm.
inline GaussianModel MakeRoomModel(std::size_t count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  GaussianModel model(0, count);
  model.Append(count);
  const double half_x = 2.0, half_y = 1.5, far_z = 5.0;
  const float face_semantic[5][3] = {{0.9f, 0.1f, 0.1f},
                                     {0.1f, 0.9f, 0.1f},
                                     {0.1f, 0.1f, 0.9f},
                                     {0.9f, 0.9f, 0.1f},
                                     {0.1f, 0.9f, 0.9f}};
  for (std::size_t i = 0; i < count; ++i) {
    const int face = static_cast<int>(i % 5);
    const double a = unit(random), b = unit(random);
    Eigen::Vector3d p;
    switch (face) {
      case 0:  // back wall
        p = {(2 * a - 1) * half_x, (2 * b - 1) * half_y, far_z};
        break;
      case 1:  // left
        p = {-half_x, (2 * b - 1) * half_y, a * far_z};
        break;
      case 2:  // right
        p = {half_x, (2 * b - 1) * half_y, a * far_z};
        break;
      case 3:  // floor
        p = {(2 * a - 1) * half_x, half_y, b * far_z};
        break;
      default:  // ceiling
        p = {(2 * a - 1) * half_x, -half_y, b * far_z};
        break;
    }
    model.position_x[i] = static_cast<float>(p.x());
    model.position_y[i] = static_cast<float>(p.y());
    model.position_z[i] = static_cast<float>(p.z());
    model.log_radius[i] = static_cast<float>(std::log(0.01 + 0.02 * unit(random)));
    model.opacity_logit[i] = static_cast<float>(1.0 + 2.0 * unit(random));
    // A checkerboard of 25 cm squares over smooth ramps: edges to fit, not only flat colour.
    const bool dark =
        (static_cast<int>(std::floor(4 * p.x())) + static_cast<int>(std::floor(4 * p.y())) +
         static_cast<int>(std::floor(4 * p.z()))) %
            2 ==
        0;
    const double colour[3] = {0.3 + 0.1 * p.x(), 0.4 + 0.1 * p.y(), dark ? 0.2 : 0.8};
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = static_cast<float>((std::clamp(colour[c], 0.0, 1.0) - 0.5) / kShC0);
      model.semantic[3 * i + c] = face_semantic[face][c];
    }
  }
  return model;
}

// Camera-to-world pose k of a path that moves 2 cm and turns 0.6 degrees per frame.
inline Pose RoomPose(int k) {
  const double angle = 0.0105 * k;
  return MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY())),
                  Eigen::Vector3d(0.02 * k - 0.3, 0.0, 0.2 + 0.005 * k));
}

struct RenderedFrame {
  Pose T_world_cam;
  ImagePyramidInput images;  // CV_32FC3 rgb and semantic in [0, 1], CV_32FC1 depth (0 = none)
};

// The frame the room shows from T_world_cam: colour clamped to [0, 1], depth = rendered mean
// depth where alpha > 0.5 (else no measurement).
inline RenderedFrame RenderRoom(const GaussianModel& room, const PinholeCamera& camera,
                                const Pose& T_world_cam, Rasterizer& rasterizer) {
  RenderOutput output;
  rasterizer.Forward(room, RenderView{camera, T_world_cam.inverse()}, &output);
  const int width = camera.width(), height = camera.height();
  RenderedFrame frame{T_world_cam, {}};
  frame.images.rgb = cv::Mat(height, width, CV_32FC3);
  frame.images.depth = cv::Mat(height, width, CV_32FC1);
  frame.images.semantic_rgb = cv::Mat(height, width, CV_32FC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        frame.images.rgb.at<cv::Vec3f>(y, x)[c] = std::clamp(output.rgb.at(c, y, x), 0.0f, 1.0f);
        frame.images.semantic_rgb.at<cv::Vec3f>(y, x)[c] =
            std::clamp(output.semantic.at(c, y, x), 0.0f, 1.0f);
      }
      const float alpha = output.alpha.at(0, y, x);
      frame.images.depth.at<float>(y, x) = alpha > 0.5f ? output.depth.at(0, y, x) / alpha : 0.0f;
    }
  }
  return frame;
}

// PSNR (dB) of a rendered [3, H, W] image against a CV_32FC3 target in [0, 1] (clamped first).
inline double RoomPsnr(const FloatImage& rendered, const cv::Mat& target) {
  double squared = 0.0;
  for (int y = 0; y < target.rows; ++y) {
    for (int x = 0; x < target.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        const double d =
            std::clamp(rendered.at(c, y, x), 0.0f, 1.0f) - target.at<cv::Vec3f>(y, x)[c];
        squared += d * d;
      }
    }
  }
  const double mean = squared / (3.0 * target.rows * target.cols);
  return 10.0 * std::log10(1.0 / std::max(mean, 1e-12));
}

}  // namespace rgbds::test

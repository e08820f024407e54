#pragma once

// Random scenes and views shared by the rasterizer tests.

#include <cstdint>
#include <random>

#include <Eigen/Geometry>

#include "reference_renderer.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::test {

struct SceneSpec {
  int gaussians = 100;
  int sh_degree = 0;
  int width = 37, height = 23;
  double fx = 41.0, fy = 29.0, cx = 15.3, cy = 13.1;  // non-square pixels, off-centre
  double min_sigma_px = 0.8, max_sigma_px = 6.0;      // screen standard deviation
  double min_depth = 1.5, max_depth = 4.0;
  double min_logit = -2.0, max_logit = 3.0;
  double centre_spread = 1.2;  // centres over [-spread, 1 + spread] of the image, relative
  double sh_rest_scale = 0.3;
  std::array<float, 3> background{0.2f, 0.1f, 0.3f};
};

struct TestScene {
  GaussianModel model;
  RenderView view;
  RasterizerOptions options;
  ReferenceView reference_view;
};

inline TestScene MakeScene(const SceneSpec& spec, std::uint32_t seed) {
  std::mt19937 rng(seed);
  auto uniform = [&rng](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  TestScene scene{GaussianModel(spec.sh_degree), {}, {}, {}};
  const Eigen::Vector3d axis = Eigen::Vector3d(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
  const Pose T_cam_world =
      MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(uniform(0.05, 0.4), axis.normalized())),
               Eigen::Vector3d(uniform(-0.5, 0.5), uniform(-0.5, 0.5), uniform(-0.5, 0.5)));
  scene.view.camera = PinholeCamera(spec.width, spec.height, spec.fx, spec.fy, spec.cx, spec.cy);
  scene.view.T_cam_world = T_cam_world;
  scene.options.background = spec.background;
  scene.options.threads = 2;
  ReferenceView& rv = scene.reference_view;
  rv.width = spec.width;
  rv.height = spec.height;
  rv.fx = spec.fx;
  rv.fy = spec.fy;
  rv.cx = spec.cx;
  rv.cy = spec.cy;
  rv.T_cam_world = T_cam_world;
  rv.near = scene.options.near;
  rv.far = scene.options.far;
  for (int c = 0; c < 3; ++c) rv.background[c] = spec.background[c];

  GaussianModel& model = scene.model;
  model.Append(static_cast<std::size_t>(spec.gaussians));
  const int rest = model.sh_coefficients() - 1;
  const Pose T_world_cam = T_cam_world.inverse();
  const double s = spec.centre_spread;
  for (int i = 0; i < spec.gaussians; ++i) {
    const double u = uniform(-(s - 1) / 2, (s + 1) / 2) * spec.width;
    const double v = uniform(-(s - 1) / 2, (s + 1) / 2) * spec.height;
    const double z = uniform(spec.min_depth, spec.max_depth);
    const Eigen::Vector3d p_cam((u - spec.cx) * z / spec.fx, (v - spec.cy) * z / spec.fy, z);
    const Eigen::Vector3d p_world = T_world_cam * p_cam;
    model.position_x[i] = static_cast<float>(p_world.x());
    model.position_y[i] = static_cast<float>(p_world.y());
    model.position_z[i] = static_cast<float>(p_world.z());
    const double sigma_px = uniform(spec.min_sigma_px, spec.max_sigma_px);
    model.log_radius[i] = static_cast<float>(std::log(sigma_px * z / spec.fx));
    model.opacity_logit[i] = static_cast<float>(uniform(spec.min_logit, spec.max_logit));
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = static_cast<float>(uniform(-2.5, 2.5));
      model.semantic[3 * i + c] = static_cast<float>(uniform(0, 1));
      for (int k = 0; k < rest; ++k) {
        model.sh_rest[(3 * i + c) * rest + k] =
            static_cast<float>(uniform(-spec.sh_rest_scale, spec.sh_rest_scale));
      }
    }
  }
  return scene;
}

}  // namespace rgbds::test

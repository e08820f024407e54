#pragma once

// A brute-force double-precision renderer of isotropic Gaussians, independent of the rasterizer's
// code: no tiles, no extents, every Gaussian tested at every pixel, one depth sort per image. It
// applies the same rules (see src/gaussian/cpu_rasterizer.h) and serves the forward comparison
// and, being in double, the finite-difference gradient checks.

#include <array>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/gaussian/gaussian_model.h"

namespace rgbds::test {

// The parameters of a GaussianModel in double, laid out the same way.
struct ReferenceScene {
  int sh_degree = 0;
  std::vector<double> position_x, position_y, position_z, log_radius, opacity_logit;
  std::vector<double> sh_dc, sh_rest, semantic;

  static ReferenceScene FromModel(const GaussianModel& model);
  std::size_t size() const { return log_radius.size(); }
};

struct ReferenceView {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Pose T_cam_world = Pose::Identity();
  double near = 0.01, far = 100.0;
  std::array<double, 3> background{};
};

// Planar like FloatImage: [3, H, W] for rgb / semantic, [H, W] for depth / alpha / contributors.
struct ReferenceImages {
  std::vector<double> rgb, depth, alpha, semantic;
  std::vector<int> contributors;
  std::vector<double> weight;  // per Gaussian: its blend weights T alpha summed over the pixels
};

// Distances of the scene from the rules' discontinuities, over every (Gaussian, pixel) pair that
// matters: finite differences are meaningful only when none is crossed by the perturbation.
struct ReferenceMargins {
  double mahalanobis = 1e30;    // min |q - 9| where o exp(-9/2) >= 1/255 (the 3-sigma cut matters)
  double log_min_alpha = 1e30;  // min |ln(255 alpha)| over pairs with q <= 9
  double max_alpha = 1e30;      // min |alpha - 0.99| over composited pairs
  double log_stop = 1e30;       // min |ln(T (1 - alpha) / 1e-4)| over tested pairs
};

ReferenceImages RenderReference(const ReferenceScene& scene, const ReferenceView& view,
                                ReferenceMargins* margins = nullptr);

}  // namespace rgbds::test

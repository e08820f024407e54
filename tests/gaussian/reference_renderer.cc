#include "reference_renderer.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rgbds::test {
namespace {

// 3DGS's real SH basis up to degree 3 at unit direction (x, y, z), written out here on its own
// (not shared with the rasterizer) so that a slip in either shows up as a mismatch.
void ShBasis(double x, double y, double z, double basis[16]) {
  basis[0] = 0.28209479177387814;
  basis[1] = -0.4886025119029199 * y;
  basis[2] = 0.4886025119029199 * z;
  basis[3] = -0.4886025119029199 * x;
  basis[4] = 1.0925484305920792 * x * y;
  basis[5] = -1.0925484305920792 * y * z;
  basis[6] = 0.31539156525252005 * (2.0 * z * z - x * x - y * y);
  basis[7] = -1.0925484305920792 * x * z;
  basis[8] = 0.5462742152960396 * (x * x - y * y);
  basis[9] = -0.5900435899266435 * y * (3.0 * x * x - y * y);
  basis[10] = 2.890611442640554 * x * y * z;
  basis[11] = -0.4570457994644658 * y * (4.0 * z * z - x * x - y * y);
  basis[12] = 0.3731763325901154 * z * (2.0 * z * z - 3.0 * x * x - 3.0 * y * y);
  basis[13] = -0.4570457994644658 * x * (4.0 * z * z - x * x - y * y);
  basis[14] = 1.445305721320277 * z * (x * x - y * y);
  basis[15] = -0.5900435899266435 * x * (x * x - 3.0 * y * y);
}

struct Projected {
  std::size_t index;  // row in the scene
  double u, v, sigma_x, sigma_y, z, opacity;
  double colour[3];
  double semantic[3];
};

}  // namespace

ReferenceScene ReferenceScene::FromModel(const GaussianModel& model) {
  ReferenceScene scene;
  scene.sh_degree = model.sh_degree();
  auto copy = [](const std::vector<float>& from) {
    return std::vector<double>(from.begin(), from.end());
  };
  scene.position_x = copy(model.position_x);
  scene.position_y = copy(model.position_y);
  scene.position_z = copy(model.position_z);
  scene.log_radius = copy(model.log_radius);
  scene.opacity_logit = copy(model.opacity_logit);
  scene.sh_dc = copy(model.sh_dc);
  scene.sh_rest = copy(model.sh_rest);
  scene.semantic = copy(model.semantic);
  return scene;
}

ReferenceImages RenderReference(const ReferenceScene& scene, const ReferenceView& view,
                                ReferenceMargins* margins) {
  const int coefficients = (scene.sh_degree + 1) * (scene.sh_degree + 1);
  const Eigen::Vector3d centre = view.T_cam_world.inverse().translation();
  std::vector<Projected> projected;
  for (std::size_t i = 0; i < scene.size(); ++i) {
    const Eigen::Vector3d mu(scene.position_x[i], scene.position_y[i], scene.position_z[i]);
    const Eigen::Vector3d p = view.T_cam_world * mu;
    if (!(p.z() > view.near && p.z() < view.far)) continue;
    Projected g;
    g.index = i;
    g.z = p.z();
    g.u = view.fx * p.x() / p.z() + view.cx;
    g.v = view.fy * p.y() / p.z() + view.cy;
    const double r = std::exp(scene.log_radius[i]);
    g.sigma_x = view.fx * r / p.z();
    g.sigma_y = view.fy * r / p.z();
    g.opacity = 1.0 / (1.0 + std::exp(-scene.opacity_logit[i]));
    const Eigen::Vector3d dir = (mu - centre).normalized();
    double basis[16];
    ShBasis(dir.x(), dir.y(), dir.z(), basis);
    for (int c = 0; c < 3; ++c) {
      double value = 0.5 + basis[0] * scene.sh_dc[3 * i + c];
      for (int k = 1; k < coefficients; ++k) {
        value += basis[k] * scene.sh_rest[(3 * i + c) * (coefficients - 1) + k - 1];
      }
      g.colour[c] = std::max(0.0, value);
      g.semantic[c] = scene.semantic[3 * i + c];
    }
    projected.push_back(g);
  }
  // Stable: equal depths keep index order, like the rasterizer's radix sort.
  std::stable_sort(projected.begin(), projected.end(),
                   [](const Projected& a, const Projected& b) { return a.z < b.z; });

  const std::size_t plane = static_cast<std::size_t>(view.width) * view.height;
  ReferenceImages images;
  images.rgb.assign(3 * plane, 0.0);
  images.depth.assign(plane, 0.0);
  images.alpha.assign(plane, 0.0);
  images.semantic.assign(3 * plane, 0.0);
  images.contributors.assign(plane, 0);
  images.weight.assign(scene.size(), 0.0);
  ReferenceMargins m;
  for (int py = 0; py < view.height; ++py) {
    for (int px = 0; px < view.width; ++px) {
      const std::size_t p = static_cast<std::size_t>(py) * view.width + px;
      double t = 1.0;
      double rgb[3] = {0, 0, 0}, sem[3] = {0, 0, 0}, depth = 0.0;
      int count = 0;
      for (const Projected& g : projected) {
        const double dx = (px - g.u) / g.sigma_x, dy = (py - g.v) / g.sigma_y;
        const double q = dx * dx + dy * dy;
        const double raw_alpha = g.opacity * std::exp(-0.5 * q);
        if (g.opacity * std::exp(-4.5) >= 1.0 / 255.0) {
          m.mahalanobis = std::min(m.mahalanobis, std::abs(q - 9.0));
        }
        if (q > 9.0) continue;
        m.log_min_alpha = std::min(m.log_min_alpha, std::abs(std::log(255.0 * raw_alpha)));
        if (raw_alpha < 1.0 / 255.0) continue;
        const double alpha = std::min(0.99, raw_alpha);
        const double t_next = t * (1.0 - alpha);
        m.log_stop = std::min(m.log_stop, std::abs(std::log(t_next / 1e-4)));
        if (t_next < 1e-4) break;
        m.max_alpha = std::min(m.max_alpha, std::abs(raw_alpha - 0.99));
        const double w = t * alpha;
        for (int c = 0; c < 3; ++c) {
          rgb[c] += w * g.colour[c];
          sem[c] += w * g.semantic[c];
        }
        depth += w * g.z;
        images.weight[g.index] += w;
        t = t_next;
        ++count;
      }
      for (int c = 0; c < 3; ++c) {
        images.rgb[c * plane + p] = rgb[c] + t * view.background[c];
        images.semantic[c * plane + p] = sem[c];
      }
      images.depth[p] = depth;
      images.alpha[p] = 1.0 - t;
      images.contributors[p] = count;
    }
  }
  if (margins != nullptr) *margins = m;
  return images;
}

}  // namespace rgbds::test

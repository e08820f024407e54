// The back-end independent parts of rasterizer.h: option checks and gradient buffers.
#include "rasterizer_checks.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/rasterizer.h"
#include "view_geometry.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace rgbds {

void RasterizerOptions::Check() const {
  // The CPU back-end processes a tile row in vectors of 16 pixels.
  RGBDS_CHECK(tile_size >= 16 && tile_size <= 64 && tile_size % 16 == 0,
              "rasterizer tile size is {}, expected 16, 32, 48 or 64 pixels", tile_size);
  RGBDS_CHECK(std::isfinite(near) && near > 0.0f, "rasterizer near plane is {}, expected > 0",
              near);
  RGBDS_CHECK(std::isfinite(far) && far > near,
              "rasterizer far plane is {}, expected a finite value > near ({})", far, near);
  for (float value : background) {
    RGBDS_CHECK(std::isfinite(value), "rasterizer background value is {}, expected finite", value);
  }
  RGBDS_CHECK(threads >= 0, "rasterizer thread count is {}, expected >= 0 (0 = OpenMP default)",
              threads);
}

void GaussianGradients::ResetFor(const GaussianModel& model) {
  const std::size_t n = model.size();
  const std::size_t rest = static_cast<std::size_t>(model.sh_coefficients() - 1);
  position_x.assign(n, 0.0f);
  position_y.assign(n, 0.0f);
  position_z.assign(n, 0.0f);
  log_radius.assign(n, 0.0f);
  opacity_logit.assign(n, 0.0f);
  sh_dc.assign(3 * n, 0.0f);
  sh_rest.assign(3 * rest * n, 0.0f);
  semantic.assign(3 * n, 0.0f);
  contribution.assign(n, 0.0f);
  has_contribution = false;
  rows.clear();
  all_rows = false;
}

void GaussianGradients::ClearRows() {
  if (all_rows) {
    for (std::vector<float>* array : {&position_x, &position_y, &position_z, &log_radius,
                                      &opacity_logit, &sh_dc, &sh_rest, &semantic, &contribution}) {
      std::fill(array->begin(), array->end(), 0.0f);
    }
    all_rows = false;
    rows.clear();
    return;
  }
  const std::size_t n = position_x.size();
  const std::size_t rest = n > 0 ? sh_rest.size() / n : 0;
  // Runs of consecutive rows (the usual case: the culler's chunks) are cleared as blocks.
  auto clear = [](std::vector<float>& array, std::size_t stride, std::size_t begin,
                  std::size_t end) {
    std::fill(array.begin() + static_cast<std::ptrdiff_t>(stride * begin),
              array.begin() + static_cast<std::ptrdiff_t>(stride * end), 0.0f);
  };
  for (std::size_t k = 0; k < rows.size();) {
    std::size_t end = k + 1;
    while (end < rows.size() && rows[end] == rows[end - 1] + 1) ++end;
    const std::size_t first_row = rows[k], end_row = first_row + (end - k);
    for (std::vector<float>* array :
         {&position_x, &position_y, &position_z, &log_radius, &opacity_logit, &contribution}) {
      clear(*array, 1, first_row, end_row);
    }
    clear(sh_dc, 3, first_row, end_row);
    clear(semantic, 3, first_row, end_row);
    clear(sh_rest, rest, first_row, end_row);
    k = end;
  }
  rows.clear();
}

void GaussianGradients::AddRows(const std::vector<std::uint32_t>& visible) {
  if (all_rows) return;
  if (rows.empty()) {
    rows = visible;
    return;
  }
  std::vector<std::uint32_t> merged;
  merged.reserve(rows.size() + visible.size());
  std::set_union(rows.begin(), rows.end(), visible.begin(), visible.end(),
                 std::back_inserter(merged));
  rows.swap(merged);
}

void CheckModel(const GaussianModel& model) {
  const std::size_t n = model.size();
  const std::size_t rest = static_cast<std::size_t>(model.sh_coefficients() - 1);
  RGBDS_CHECK(model.position_x.size() == n && model.position_y.size() == n &&
                  model.position_z.size() == n && model.opacity_logit.size() == n &&
                  model.sh_dc.size() == 3 * n && model.sh_rest.size() == 3 * rest * n &&
                  model.semantic.size() == 3 * n,
              "Gaussian model arrays are inconsistent with its size {} (sh degree {})", n,
              model.sh_degree());
  RGBDS_CHECK(n < (std::size_t{1} << 31), "{} Gaussians exceed the rasterizer's 2^31 limit", n);
}

void CheckGradients(const GaussianModel& model, const GaussianGradients& gradients) {
  const std::size_t n = model.size();
  const std::size_t rest = static_cast<std::size_t>(model.sh_coefficients() - 1);
  RGBDS_CHECK(gradients.position_x.size() == n && gradients.position_y.size() == n &&
                  gradients.position_z.size() == n && gradients.log_radius.size() == n &&
                  gradients.opacity_logit.size() == n && gradients.sh_dc.size() == 3 * n &&
                  gradients.sh_rest.size() == 3 * rest * n && gradients.semantic.size() == 3 * n &&
                  gradients.contribution.size() == n,
              "Gaussian gradients are not sized for the model of {} Gaussians (call ResetFor)", n);
}

void CheckGradientImage(const FloatImage& image, int channels, const char* name, int width,
                        int height) {
  if (image.empty()) return;
  RGBDS_CHECK(image.width == width && image.height == height && image.channels == channels,
              "{} gradient image is {}x{}x{}, expected {}x{}x{} (or empty for zero)", name,
              image.width, image.height, image.channels, width, height, channels);
}

}  // namespace rgbds

namespace rgbds::raster {

ViewGeometry<double> MakeViewGeometry(const RenderView& view, const RasterizerOptions& options) {
  ViewGeometry<double> geometry;
  const Eigen::Matrix3d rotation = view.T_cam_world.rotation();
  const Eigen::Vector3d translation = view.T_cam_world.translation();
  const Eigen::Vector3d centre = -rotation.transpose() * translation;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) geometry.rotation[c][r] = rotation(r, c);  // GLM: [column][row]
    geometry.translation[r] = translation[r];
    geometry.centre[r] = centre[r];
  }
  geometry.fx = view.camera.fx();
  geometry.fy = view.camera.fy();
  geometry.cx = view.camera.cx();
  geometry.cy = view.camera.cy();
  geometry.near = options.near;
  geometry.far = options.far;
  return geometry;
}

}  // namespace rgbds::raster

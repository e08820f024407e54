// The back-end independent parts of rasterizer.h: option checks and gradient buffers.
#include "rasterizer_checks.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/rasterizer.h"

#include <cmath>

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
                  gradients.sh_rest.size() == 3 * rest * n && gradients.semantic.size() == 3 * n,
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

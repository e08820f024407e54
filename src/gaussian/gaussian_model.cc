#include "rgbds/gaussian/gaussian_model.h"

#include "rgbds/core/error.h"

namespace rgbds {

GaussianModel::GaussianModel(int sh_degree, std::size_t max_size)
    : sh_degree_(sh_degree), max_size_(max_size) {
  RGBDS_CHECK(sh_degree >= 0 && sh_degree <= 3, "SH degree is {}, expected 0 to 3", sh_degree);
  RGBDS_CHECK(max_size > 0, "maximum Gaussian count is 0, expected a positive capacity");
}

void GaussianModel::Reserve(std::size_t capacity) {
  const std::size_t rest = static_cast<std::size_t>(sh_coefficients() - 1);
  position_x.reserve(capacity);
  position_y.reserve(capacity);
  position_z.reserve(capacity);
  log_radius.reserve(capacity);
  opacity_logit.reserve(capacity);
  sh_dc.reserve(3 * capacity);
  sh_rest.reserve(3 * rest * capacity);
  semantic.reserve(3 * capacity);
  anchor_keyframe.reserve(capacity);
}

std::size_t GaussianModel::Append(std::size_t count) {
  const std::size_t first = size();
  RGBDS_CHECK(first + count <= max_size_,
              "cannot add {} Gaussians to {}: the map is limited to {} (Gaussian.maxGaussians)",
              count, first, max_size_);
  const std::size_t n = first + count;
  const std::size_t rest = static_cast<std::size_t>(sh_coefficients() - 1);
  position_x.resize(n, 0.0f);
  position_y.resize(n, 0.0f);
  position_z.resize(n, 0.0f);
  log_radius.resize(n, 0.0f);
  opacity_logit.resize(n, 0.0f);
  sh_dc.resize(3 * n, 0.0f);
  sh_rest.resize(3 * rest * n, 0.0f);
  semantic.resize(3 * n, 0.0f);
  anchor_keyframe.resize(n, 0);
  return first;
}

void GaussianModel::Compact(const std::vector<bool>& keep, int threads) {
  RGBDS_CHECK(keep.size() == size(), "keep mask has {} entries, expected one per Gaussian ({})",
              keep.size(), size());
  const std::size_t rest = static_cast<std::size_t>(sh_coefficients() - 1);
  // The arrays are independent: compacted side by side (densify and prune run on maps of
  // millions of Gaussians).
#pragma omp parallel for num_threads(threads > 1 ? threads : 1) \
    schedule(dynamic, 1) if (threads > 1 && size() > 16384)
  for (int array = 0; array < 9; ++array) {
    switch (array) {
      case 0:
        CompactRows(position_x, keep, 1);
        break;
      case 1:
        CompactRows(position_y, keep, 1);
        break;
      case 2:
        CompactRows(position_z, keep, 1);
        break;
      case 3:
        CompactRows(log_radius, keep, 1);
        break;
      case 4:
        CompactRows(opacity_logit, keep, 1);
        break;
      case 5:
        CompactRows(sh_dc, keep, 3);
        break;
      case 6:
        if (rest > 0) CompactRows(sh_rest, keep, 3 * rest);
        break;
      case 7:
        CompactRows(semantic, keep, 3);
        break;
      default:
        CompactRows(anchor_keyframe, keep, 1);
        break;
    }
  }
}

}  // namespace rgbds

#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rgbds {

// Isotropic 3D Gaussians in structure-of-arrays form: one contiguous float array per parameter so
// that the rasterizer's inner loops read unit-stride memory and vectorise.
//
// Parameters of Gaussian i (all float32):
//   position_x/y/z[i]      world position mu (metres)
//   log_radius[i]          log of the isotropic standard deviation r (metres)
//   opacity_logit[i]       logit of the opacity o = sigmoid(opacity_logit)
//   sh_dc[3 i + c]         degree-0 SH coefficient of colour channel c (RGB); colour =
//                          0.5 + C0 * sh_dc + higher bands, C0 = 0.28209479177387814 (3DGS)
//   sh_rest[(3 i + c) * (K - 1) + k - 1]   band coefficient k = 1..K-1 of channel c,
//                          K = (sh_degree + 1)^2; empty for degree 0, so degree 0 costs nothing
//   semantic[3 i + c]      view-independent semantic colour in [0, 1] (RGB)
//   anchor_keyframe[i]     id of the keyframe the Gaussian was seeded from (follows its pose)
//
// Capacity: Reserve() once; Append() and Compact() never reallocate while the size stays within
// the reserved capacity. max_size is a hard limit (Append beyond it throws rgbds::Error).
class GaussianModel {
 public:
  explicit GaussianModel(int sh_degree = 0, std::size_t max_size = 2'000'000);

  int sh_degree() const { return sh_degree_; }
  // (sh_degree + 1)^2 coefficients per colour channel.
  int sh_coefficients() const { return (sh_degree_ + 1) * (sh_degree_ + 1); }
  std::size_t size() const { return log_radius.size(); }
  std::size_t max_size() const { return max_size_; }

  void Reserve(std::size_t capacity);
  // Appends `count` Gaussians with zero parameters (radius 1 m, opacity 0.5, grey) and returns the
  // index of the first; the caller fills them in. Throws rgbds::Error beyond max_size.
  std::size_t Append(std::size_t count);
  // Keeps the Gaussians whose keep[i] is true, preserving their order (prune). `threads` > 1
  // compacts the arrays side by side (OpenMP; large maps only).
  void Compact(const std::vector<bool>& keep, int threads = 1);

  std::vector<float> position_x, position_y, position_z;
  std::vector<float> log_radius;
  std::vector<float> opacity_logit;
  std::vector<float> sh_dc;     // [N, 3]
  std::vector<float> sh_rest;   // [N, 3, K - 1]
  std::vector<float> semantic;  // [N, 3]
  std::vector<std::uint32_t> anchor_keyframe;

 private:
  int sh_degree_;
  std::size_t max_size_;
};

// Keeps the rows (`stride` values each) whose keep[i] is true, in order, and shrinks `values` to
// them: GaussianModel::Compact's rule, shared by every per-Gaussian array that follows the model
// (optimiser moments, mapper statistics).
template <typename T>
void CompactRows(std::vector<T>& values, const std::vector<bool>& keep, std::size_t stride = 1) {
  std::size_t write = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    if (write != i) {
      std::copy_n(values.begin() + i * stride, stride, values.begin() + write * stride);
    }
    ++write;
  }
  values.resize(write * stride);
}

// 3DGS's degree-0 SH constant: colour = 0.5 + kShC0 * sh_dc.
inline constexpr float kShC0 = 0.28209479177387814f;

}  // namespace rgbds

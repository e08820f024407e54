// GaussianMapper's seeding: new Gaussians where a new keyframe shows what the map does not
// explain, on a grid that follows the image's content (SeedingOptions).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <omp.h>

#include "gaussian_mapper_internal.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {

using mapper_internal::Logit;

namespace {

// Luminance range (max - min, 0..1) of the rgb pixels [u0, u1) x [v0, v1) of a planar image.
float ContrastOf(const FloatImage& rgb, int u0, int v0, int u1, int v1) {
  float low = 1e9f;
  float high = -1e9f;
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) {
      const float luminance =
          0.299f * rgb.at(0, v, u) + 0.587f * rgb.at(1, v, u) + 0.114f * rgb.at(2, v, u);
      low = std::min(low, luminance);
      high = std::max(high, luminance);
    }
  }
  return high - low;
}

}  // namespace

std::size_t GaussianMapper::Seed(const Keyframe& keyframe) {
  const ImagePyramidLevel& level = keyframe.pyramid.level(0);
  if (level.depth.empty()) return 0;
  const SeedingOptions& seeding = options_.seeding;
  const PinholeCamera& camera = level.camera;
  const int stride = seeding.stride;
  const int width = camera.width();
  const int height = camera.height();

  // What the map already explains, seen from this keyframe.
  const bool have_map = model_.size() > 0;
  if (have_map) RenderModel(RenderView{camera, keyframe.T_world_cam.inverse()}, &render_);
  SyncToHost();  // seeding (and pruning for room) change the host copy

  struct Candidate {
    int u, v;
    float depth;
    float stride;  // of the grid it was drawn from: sets its radius
  };
  std::vector<Candidate> candidates;
  candidates.reserve(static_cast<std::size_t>(width / stride + 1) * (height / stride + 1));
  const bool check_colour = have_map && seeding.colour_error > 0.0f;
  auto consider = [&](int u, int v, int grid_stride) {
    if (u >= width || v >= height) return;
    const float depth = level.depth.at(0, v, u);
    if (!(depth > 0.0f) || !std::isfinite(depth)) return;
    if (!level.mask.empty() && level.mask.at(0, v, u) <= 0.0f) return;
    if (have_map) {
      const float alpha = render_.alpha.at(0, v, u);
      if (alpha >= seeding.alpha_threshold) {
        const float rendered_depth = render_.depth.at(0, v, u) / alpha;
        bool explained = std::abs(rendered_depth - depth) <= seeding.depth_error_ratio * depth;
        if (explained && check_colour) {
          float error = 0.0f;
          for (int c = 0; c < 3; ++c) {
            error = std::max(error, std::abs(render_.rgb.at(c, v, u) - level.rgb.at(c, v, u)));
          }
          explained = error <= seeding.colour_error;
        }
        if (explained) return;
      }
    }
    candidates.push_back({u, v, depth, static_cast<float>(grid_stride)});
  };

  const int fine = seeding.detail_stride;  // 0 (off) or below stride (SeedingOptions::Check)
  const bool adaptive = fine > 0 || seeding.flat_contrast > 0.0f;
  // Blocks of kBlock x kBlock cells, row-major inside a block and among blocks, so that
  // consecutive rows lie close together in space (ViewCuller's chunks). A cell is one grid pixel
  // (stride x stride pixels), or with the adaptive grid 2 stride x 2 stride pixels.
  constexpr int kBlock = 16;
  const int cell = adaptive ? 2 * stride : stride;
  const int block_width = kBlock * cell;
  for (int block_v = 0; block_v < height; block_v += block_width) {
    for (int block_u = 0; block_u < width; block_u += block_width) {
      const int v_end = std::min(height, block_v + block_width);
      const int u_end = std::min(width, block_u + block_width);
      for (int v0 = block_v; v0 < v_end; v0 += cell) {
        for (int u0 = block_u; u0 < u_end; u0 += cell) {
          if (!adaptive) {
            consider(u0 + stride / 2, v0 + stride / 2, stride);
            continue;
          }
          const int u1 = std::min(width, u0 + cell);
          const int v1 = std::min(height, v0 + cell);
          if (seeding.flat_contrast > 0.0f &&
              ContrastOf(level.rgb, u0, v0, u1, v1) < seeding.flat_contrast) {
            // One seed for the flat cell, at its centre (inside a partial cell at the border).
            consider(std::min(u0 + stride, u1 - 1), std::min(v0 + stride, v1 - 1), 2 * stride);
            continue;
          }
          // Four grid pixels, each at the detail stride where its own pixels vary.
          for (int sv = v0; sv < v1; sv += stride) {
            for (int su = u0; su < u1; su += stride) {
              if (fine > 0 && ContrastOf(level.rgb, su, sv, std::min(width, su + stride),
                                         std::min(height, sv + stride)) > seeding.detail_contrast) {
                for (int v = sv + fine / 2; v < std::min(v1, sv + stride); v += fine) {
                  for (int u = su + fine / 2; u < std::min(u1, su + stride); u += fine) {
                    consider(u, v, fine);
                  }
                }
              } else {
                consider(su + stride / 2, sv + stride / 2, stride);
              }
            }
          }
        }
      }
    }
  }
  if (candidates.empty()) return 0;

  std::size_t count = candidates.size();
  const std::size_t budget = options_.densify.max_gaussians;
  if (count > budget) count = budget;
  if (model_.size() + count > budget) PruneLeastOpaque(model_.size() + count - budget);
  if (count < candidates.size()) {
    // More seeds than the whole budget: keep an even subset.
    std::vector<Candidate> subset;
    subset.reserve(count);
    for (std::size_t k = 0; k < count; ++k)
      subset.push_back(candidates[k * candidates.size() / count]);
    candidates.swap(subset);
  }

  ChangedOnHost();
  const std::size_t first = AppendAll(count);
  const double focal = 0.5 * (camera.fx() + camera.fy());
  const float radius_per_metre_and_stride = static_cast<float>(seeding.radius_scale / focal);
  const float opacity_logit = Logit(seeding.initial_opacity);
  const bool have_semantic = !level.semantic.empty();
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  const std::ptrdiff_t seeds = static_cast<std::ptrdiff_t>(count);
#pragma omp parallel for num_threads(team) schedule(static) if (seeds > 4096)
  for (std::ptrdiff_t k = 0; k < seeds; ++k) {
    const Candidate& candidate = candidates[static_cast<std::size_t>(k)];
    const std::size_t i = first + static_cast<std::size_t>(k);
    const Eigen::Vector3d p_cam =
        camera.BackProject(Eigen::Vector2d(candidate.u, candidate.v), candidate.depth);
    const Eigen::Vector3d p_world = keyframe.T_world_cam * p_cam;
    model_.position_x[i] = static_cast<float>(p_world.x());
    model_.position_y[i] = static_cast<float>(p_world.y());
    model_.position_z[i] = static_cast<float>(p_world.z());
    model_.log_radius[i] =
        std::log(radius_per_metre_and_stride * candidate.stride * candidate.depth);
    model_.opacity_logit[i] = opacity_logit;
    for (int c = 0; c < 3; ++c) {
      model_.sh_dc[3 * i + c] = (level.rgb.at(c, candidate.v, candidate.u) - 0.5f) / kShC0;
      model_.semantic[3 * i + c] =
          have_semantic ? level.semantic.at(c, candidate.v, candidate.u) : 0.0f;
    }
    model_.anchor_keyframe[i] = keyframe.id;
  }
  return count;
}

}  // namespace rgbds

// GaussianMapper: densification statistics, densify and prune, and the per-Gaussian arrays that
// follow the model (the rest of the class is in gaussian_mapper.cc).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <utility>

#include "gaussian_mapper_internal.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {

using mapper_internal::CheckKeyframePose;
using mapper_internal::Logit;
namespace {

// Copies row `from` of every per-Gaussian array of `model` to row `to`.
void CopyGaussian(GaussianModel& model, std::size_t from, std::size_t to) {
  model.position_x[to] = model.position_x[from];
  model.position_y[to] = model.position_y[from];
  model.position_z[to] = model.position_z[from];
  model.log_radius[to] = model.log_radius[from];
  model.opacity_logit[to] = model.opacity_logit[from];
  for (int c = 0; c < 3; ++c) {
    model.sh_dc[3 * to + c] = model.sh_dc[3 * from + c];
    model.semantic[3 * to + c] = model.semantic[3 * from + c];
  }
  const std::size_t rest = 3 * static_cast<std::size_t>(model.sh_coefficients() - 1);
  std::copy_n(model.sh_rest.begin() + from * rest, rest, model.sh_rest.begin() + to * rest);
  model.anchor_keyframe[to] = model.anchor_keyframe[from];
}

}  // namespace

namespace mapper_internal {

void AccumulateViewSpaceGradients(const GaussianModel& model, const GaussianGradients& gradients,
                                  const RenderView& view, long long iteration, int threads,
                                  std::vector<float>* gradient_sum,
                                  std::vector<std::uint32_t>* visible_count,
                                  std::vector<long long>* last_visible) {
  // View-space gradient in 3DGS's units: the gradient with respect to the projected mean in
  // normalised device coordinates, |dL/du| W/2 and |dL/dv| H/2. The rasterizer gives dL/d mu in
  // world coordinates; its component parallel to the image plane, times z / f, is the pixel
  // gradient (the projection's Jacobian at the mean is f / z along x and y).
  const Eigen::Matrix3f rotation = view.T_cam_world.linear().cast<float>();
  const Eigen::Vector3f translation = view.T_cam_world.translation().cast<float>();
  const float half_width = 0.5f * static_cast<float>(view.camera.width());
  const float half_height = 0.5f * static_cast<float>(view.camera.height());
  const float inverse_fx = 1.0f / static_cast<float>(view.camera.fx());
  const float inverse_fy = 1.0f / static_cast<float>(view.camera.fy());
  // The rows Backward() listed, every row where a back-end lists none (a row out of view has a
  // zero gradient and is skipped below anyway).
  const bool every_row = gradients.all_rows;
  const std::ptrdiff_t count =
      static_cast<std::ptrdiff_t>(every_row ? model.size() : gradients.rows.size());
  float* const sums = gradient_sum->data();
  std::uint32_t* const views = visible_count->data();
  long long* const stamps = last_visible->data();
  const int team = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for num_threads(team) schedule(static) if (count > 16384)
  for (std::ptrdiff_t k = 0; k < count; ++k) {
    const std::size_t i =
        every_row ? static_cast<std::size_t>(k) : gradients.rows[static_cast<std::size_t>(k)];
    // A Gaussian that composited anywhere has a non-zero opacity gradient.
    if (gradients.opacity_logit[i] == 0.0f) continue;
    const Eigen::Vector3f p(model.position_x[i], model.position_y[i], model.position_z[i]);
    const float z = (rotation.row(2).dot(p)) + translation.z();
    const Eigen::Vector3f g_world(gradients.position_x[i], gradients.position_y[i],
                                  gradients.position_z[i]);
    const Eigen::Vector3f g_cam = rotation * g_world;
    const float gu = g_cam.x() * z * inverse_fx * half_width;
    const float gv = g_cam.y() * z * inverse_fy * half_height;
    sums[i] += std::sqrt(gu * gu + gv * gv);
    ++views[i];
    stamps[i] = iteration;
  }
}

}  // namespace mapper_internal

void GaussianMapper::AccumulateDensifyStatistics(const RenderView& view) {
  // Contributions are counted for the listed rows only (with every row listed, a row out of view
  // would count as a view it contributed nothing to), in full-resolution pixels.
  if (gradients_.has_contribution && !gradients_.all_rows) {
    const float pixel_scale =
        static_cast<float>(camera_.width()) / static_cast<float>(view.camera.width());
    const float contribution_scale = pixel_scale * pixel_scale;
    for (const std::uint32_t i : gradients_.rows) {
      contribution_max_[i] =
          std::max(contribution_max_[i], contribution_scale * gradients_.contribution[i]);
      ++contribution_views_[i];
    }
  }
  mapper_internal::AccumulateViewSpaceGradients(model_, gradients_, view, iterations_,
                                                options_.threads, &gradient_sum_, &visible_count_,
                                                &last_visible_);
}

void GaussianMapper::DensifyAndPrune() {
  const DensifyOptions& densify = options_.densify;
  const std::size_t count = model_.size();
  if (count == 0) return;

  // Prune first, so clones and splits are taken from the Gaussians that stay. One parallel pass
  // decides every row, a serial one (a byte per row) gathers the lists in row order.
  enum Decision : std::uint8_t { kKeep, kPrune, kClone, kSplit };
  decisions_.resize(count);
  const float prune_logit = densify.prune_opacity > 0.0f ? Logit(densify.prune_opacity)
                                                         : -std::numeric_limits<float>::infinity();
  const float max_log_radius = std::log(densify.max_radius);
  const float split_log_radius = std::log(densify.split_radius);
  const bool prune_faint = densify.prune_contribution > 0.0f;
  const std::uint32_t faint_views = static_cast<std::uint32_t>(densify.contribution_views);
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  std::size_t faint_count = 0;
#pragma omp parallel for num_threads(team) schedule(static) if (count > 16384) \
    reduction(+ : faint_count)
  for (std::size_t i = 0; i < count; ++i) {
    const bool transparent = model_.opacity_logit[i] < prune_logit;
    const bool oversized = model_.log_radius[i] > max_log_radius;
    const bool unseen = iterations_ - last_visible_[i] > densify.visibility_window;
    const bool faint = prune_faint && contribution_views_[i] >= faint_views &&
                       contribution_max_[i] < densify.prune_contribution;
    Decision decision = kKeep;
    if (transparent || oversized || unseen || faint) {
      decision = kPrune;
      faint_count += (faint && !transparent && !oversized && !unseen) ? 1 : 0;
    } else if (visible_count_[i] > 0 && gradient_sum_[i] / static_cast<float>(visible_count_[i]) >
                                            densify.gradient_threshold) {
      decision = model_.log_radius[i] <= split_log_radius ? kClone : kSplit;
    }
    decisions_[i] = decision;
  }
  std::vector<bool> keep(count, true);
  std::vector<std::size_t> clones;
  std::vector<std::size_t> splits;
  std::size_t pruned = 0;
  for (std::size_t i = 0; i < count; ++i) {
    switch (decisions_[i]) {
      case kKeep:
        break;
      case kPrune:
        keep[i] = false;
        ++pruned;
        break;
      case kClone:
        clones.push_back(i);
        break;
      case kSplit:
        splits.push_back(i);
        break;
    }
  }
  // Respect the budget: the Gaussians with the largest gradients first would be ideal; keeping the
  // lists in index order and truncating is simpler and the budget is a safety limit.
  const std::size_t children = static_cast<std::size_t>(densify.split_children);
  const std::size_t kept = count - pruned;
  std::size_t room = densify.max_gaussians > kept ? densify.max_gaussians - kept : 0;
  if (clones.size() > room) clones.resize(room);
  room -= clones.size();
  // A split replaces one Gaussian by `children`: it needs children - 1 rows of room.
  const std::size_t max_splits = room / (children - 1);
  if (splits.size() > max_splits) splits.resize(max_splits);

  // New rows are appended before compaction so that row indices stay valid while copying.
  const std::size_t added = clones.size() + children * splits.size();
  std::size_t row = added > 0 ? AppendAll(added) : count;
  for (const std::size_t i : clones) CopyGaussian(model_, i, row++);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  const float log_shrink = std::log(densify.split_shrink);
  for (const std::size_t i : splits) {
    const float radius = std::exp(model_.log_radius[i]);
    for (std::size_t c = 0; c < children; ++c) {
      CopyGaussian(model_, i, row);
      model_.position_x[row] += radius * normal(random_);
      model_.position_y[row] += radius * normal(random_);
      model_.position_z[row] += radius * normal(random_);
      model_.log_radius[row] -= log_shrink;
      ++row;
    }
    keep[i] = false;
  }
  keep.resize(model_.size(), true);
  CompactAll(keep);
  counters_.cloned += clones.size();
  counters_.split += splits.size();
  counters_.pruned += pruned;
  counters_.pruned_contribution += faint_count;

  // Statistics restart after every pass (3DGS resets its accumulators when it densifies).
  std::fill(gradient_sum_.begin(), gradient_sum_.end(), 0.0f);
  std::fill(visible_count_.begin(), visible_count_.end(), 0u);
  std::fill(contribution_max_.begin(), contribution_max_.end(), 0.0f);
  std::fill(contribution_views_.begin(), contribution_views_.end(), 0u);
}

void GaussianMapper::PruneLeastOpaque(std::size_t count) {
  if (count == 0) return;
  count = std::min(count, model_.size());
  std::vector<std::size_t> order(model_.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count - 1),
                   order.end(), [this](std::size_t a, std::size_t b) {
                     return model_.opacity_logit[a] < model_.opacity_logit[b] ||
                            (model_.opacity_logit[a] == model_.opacity_logit[b] && a < b);
                   });
  std::vector<bool> keep(model_.size(), true);
  for (std::size_t k = 0; k < count; ++k) keep[order[k]] = false;
  CompactAll(keep);
  counters_.pruned += count;
}

std::size_t GaussianMapper::AppendAll(std::size_t count) {
  const std::size_t first = model_.Append(count);
  optimizer_.Append(count);
  gradient_sum_.resize(model_.size(), 0.0f);
  visible_count_.resize(model_.size(), 0u);
  last_visible_.resize(model_.size(), iterations_);
  contribution_max_.resize(model_.size(), 0.0f);
  contribution_views_.resize(model_.size(), 0u);
  culler_stale_ = true;
  return first;
}

void GaussianMapper::CompactAll(const std::vector<bool>& keep) {
  model_.Compact(keep, options_.threads > 0 ? options_.threads : omp_get_max_threads());
  optimizer_.Compact(keep);
  CompactRows(gradient_sum_, keep);
  CompactRows(visible_count_, keep);
  CompactRows(last_visible_, keep);
  CompactRows(contribution_max_, keep);
  CompactRows(contribution_views_, keep);
  culler_stale_ = true;
}

}  // namespace rgbds

#include "rgbds/gaussian/view_culler.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// The rasterizer keeps Gaussian i (cpu_rasterizer.cc, SortByDepth) only if, with
// p = T_cam_world mu_i, rho = 3.01 exp(log_radius_i) and z = p.z:
//   near < z < far,  fx (p.x + rho) + (cx + 1) z >= 0,  -fx (p.x - rho) + (W - cx) z >= 0,
// and the same two in y (the on-screen test u + ex >= 0, u - ex <= W - 1 with ex = fx rho / z + 1,
// multiplied by z > 0). The points p +- rho e_x lie on the sphere of radius rho around mu, and a
// chunk's box holds that sphere for every member, so when a plane below is negative over the whole
// box, every member fails the matching test. The planes use a 2-pixel margin (one more than the
// rasterizer's) and near/far widened by 1e-6 relative: they absorb the rounding of evaluating the
// same quantities in another order (~1e-15 relative, in double on both sides).
struct Plane {
  double normal[3];
  double offset;
};

int ViewPlanes(const RenderView& view, const RasterizerOptions& options, Plane planes[6]) {
  constexpr double kMarginPixels = 2.0;
  const double fx = view.camera.fx(), fy = view.camera.fy();
  const double cx = view.camera.cx(), cy = view.camera.cy();
  const double width = view.camera.width(), height = view.camera.height();
  const double near = options.near - 1e-6 * (1.0 + std::abs(options.near));
  const double far = options.far + 1e-6 * (1.0 + std::abs(options.far));
  // In camera coordinates: inside where normal . p + offset >= 0.
  const Plane camera_planes[6] = {
      {{0.0, 0.0, 1.0}, -near},
      {{0.0, 0.0, -1.0}, far},
      {{fx, 0.0, cx + kMarginPixels}, 0.0},
      {{-fx, 0.0, width - 1.0 + kMarginPixels - cx}, 0.0},
      {{0.0, fy, cy + kMarginPixels}, 0.0},
      {{0.0, -fy, height - 1.0 + kMarginPixels - cy}, 0.0},
  };
  // p_cam = R p_world + t: normal_world = R^T normal_cam, offset_world = normal_cam . t + offset.
  const Eigen::Matrix3d rotation = view.T_cam_world.rotation();
  const Eigen::Vector3d translation = view.T_cam_world.translation();
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d n(camera_planes[k].normal[0], camera_planes[k].normal[1],
                            camera_planes[k].normal[2]);
    const Eigen::Vector3d world = rotation.transpose() * n;
    for (int c = 0; c < 3; ++c) planes[k].normal[c] = world[c];
    planes[k].offset = n.dot(translation) + camera_planes[k].offset;
  }
  return 6;
}

}  // namespace

ViewCuller::ViewCuller(std::size_t chunk_rows, int threads)
    : chunk_rows_(chunk_rows), threads_(threads) {
  RGBDS_CHECK(chunk_rows >= 1, "view culler: chunk_rows is 0, expected at least 1 row per chunk");
  RGBDS_CHECK(threads >= 0, "view culler: threads is {}, expected >= 0 (0 = all)", threads);
  nodes_.assign(2, Box{{kInfinity, kInfinity, kInfinity}, {-kInfinity, -kInfinity, -kInfinity}});
}

ViewCuller::Box ViewCuller::ChunkBox(const GaussianModel& model, std::size_t chunk) const {
  const std::size_t begin = chunk * chunk_rows_;
  const std::size_t end = std::min(model.size(), begin + chunk_rows_);
  float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                 std::numeric_limits<float>::infinity()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  float max_log_radius = -std::numeric_limits<float>::infinity();
  const float* position[3] = {model.position_x.data(), model.position_y.data(),
                              model.position_z.data()};
  // NaN coordinates and radii drop out of the comparisons: the rasterizer culls such a Gaussian
  // (a NaN centre or extent fails its tests), so it needs no room in the box.
  for (std::size_t i = begin; i < end; ++i) {
    for (int c = 0; c < 3; ++c) {
      const float value = position[c][i];
      lo[c] = value < lo[c] ? value : lo[c];
      hi[c] = value > hi[c] ? value : hi[c];
    }
    const float log_radius = model.log_radius[i];
    max_log_radius = log_radius > max_log_radius ? log_radius : max_log_radius;
  }
  Box box;
  // exp is monotone: 3.01 exp(max log r) bounds every member's 3.01 r (computed alike in double);
  // the factor covers libm's last-bit differences.
  const double rho = 3.01 * std::exp(static_cast<double>(max_log_radius)) * (1.0 + 1e-9);
  for (int c = 0; c < 3; ++c) {
    if (lo[c] > hi[c]) {  // no finite member: an empty box
      box.lo[c] = kInfinity;
      box.hi[c] = -kInfinity;
      continue;
    }
    box.lo[c] = static_cast<double>(lo[c]) - rho;
    box.hi[c] = static_cast<double>(hi[c]) + rho;
  }
  return box;
}

void ViewCuller::Rebuild(const GaussianModel& model) {
  rows_ = model.size();
  chunks_ = (rows_ + chunk_rows_ - 1) / chunk_rows_;
  leaves_ = 1;
  while (leaves_ < chunks_) leaves_ *= 2;
  const Box empty{{kInfinity, kInfinity, kInfinity}, {-kInfinity, -kInfinity, -kInfinity}};
  nodes_.assign(2 * leaves_, empty);
  const std::ptrdiff_t chunks = static_cast<std::ptrdiff_t>(chunks_);
  const int team = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel for num_threads(team) schedule(static) if (chunks > 64)
  for (std::ptrdiff_t c = 0; c < chunks; ++c) {
    nodes_[leaves_ + static_cast<std::size_t>(c)] = ChunkBox(model, static_cast<std::size_t>(c));
  }
  UpdateTree();
}

void ViewCuller::Refit(const GaussianModel& model, const std::vector<std::uint32_t>& rows) {
  RGBDS_CHECK(model.size() == rows_,
              "view culler: the model holds {} Gaussians, the culler was built for {} (Rebuild "
              "after appending or removing)",
              model.size(), rows_);
  changed_list_.clear();
  for (const std::uint32_t row : rows) {
    const std::uint32_t chunk = static_cast<std::uint32_t>(row / chunk_rows_);
    if (changed_list_.empty() || changed_list_.back() != chunk) changed_list_.push_back(chunk);
  }
  RefitList(model);
}

void ViewCuller::RefitChunks(const GaussianModel& model, const std::vector<std::uint8_t>& changed) {
  RGBDS_CHECK(model.size() == rows_ && changed.size() == chunks_,
              "view culler: refit of {} chunks for {} Gaussians, the culler holds {} chunks of "
              "{} Gaussians",
              changed.size(), model.size(), chunks_, rows_);
  changed_list_.clear();
  for (std::size_t c = 0; c < chunks_; ++c) {
    if (changed[c] != 0) changed_list_.push_back(static_cast<std::uint32_t>(c));
  }
  RefitList(model);
}

void ViewCuller::RefitList(const GaussianModel& model) {
  if (changed_list_.empty()) return;
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(changed_list_.size());
  const int team = threads_ > 0 ? threads_ : omp_get_max_threads();
#pragma omp parallel for num_threads(team) schedule(static) if (count > 64)
  for (std::ptrdiff_t k = 0; k < count; ++k) {
    const std::size_t chunk = changed_list_[static_cast<std::size_t>(k)];
    nodes_[leaves_ + chunk] = ChunkBox(model, chunk);
  }
  UpdateTree();
}

// Every inner node from the leaves up: a few thousand box unions even for millions of
// Gaussians, cheaper than tracking which paths changed.
void ViewCuller::UpdateTree() {
  for (std::size_t k = leaves_ - 1; k >= 1; --k) {
    const Box& left = nodes_[2 * k];
    const Box& right = nodes_[2 * k + 1];
    Box& box = nodes_[k];
    for (int c = 0; c < 3; ++c) {
      box.lo[c] = std::min(left.lo[c], right.lo[c]);
      box.hi[c] = std::max(left.hi[c], right.hi[c]);
    }
  }
}

void ViewCuller::Candidates(const RenderView& view, const RasterizerOptions& options,
                            std::vector<std::uint32_t>* rows) const {
  rows->clear();
  if (rows_ == 0) return;
  Plane planes[6];
  const int plane_count = ViewPlanes(view, options, planes);
  const unsigned all_planes = (1u << plane_count) - 1u;

  struct Entry {
    std::size_t node, first_chunk, span;
    unsigned planes;  // planes the node is not yet known to be inside of
  };
  Entry stack[64];
  int top = 0;
  stack[top++] = {1, 0, leaves_, all_planes};
  auto emit = [&](std::size_t first_chunk, std::size_t span) {
    const std::size_t begin = first_chunk * chunk_rows_;
    const std::size_t end = std::min(rows_, (first_chunk + span) * chunk_rows_);
    for (std::size_t row = begin; row < end; ++row)
      rows->push_back(static_cast<std::uint32_t>(row));
  };
  while (top > 0) {
    const Entry entry = stack[--top];
    if (entry.first_chunk >= chunks_) continue;
    const Box& box = nodes_[entry.node];
    if (box.lo[0] > box.hi[0]) continue;  // empty
    unsigned remaining = entry.planes;
    bool outside = false;
    for (int k = 0; k < plane_count && !outside; ++k) {
      if ((remaining & (1u << k)) == 0) continue;
      const Plane& plane = planes[k];
      double most = plane.offset, least = plane.offset;
      for (int c = 0; c < 3; ++c) {
        const double a = plane.normal[c] * box.lo[c], b = plane.normal[c] * box.hi[c];
        most += a > b ? a : b;
        least += a < b ? a : b;
      }
      // NaN (an unbounded box) is neither: the node is kept and looked into.
      if (most < 0.0) outside = true;
      if (least >= 0.0) remaining &= ~(1u << k);
    }
    if (outside) continue;
    if (remaining == 0 || entry.span == 1) {
      emit(entry.first_chunk, entry.span);
      continue;
    }
    const std::size_t half = entry.span / 2;
    // Right first, so the left subtree (lower rows) is emitted first: ascending rows.
    stack[top++] = {2 * entry.node + 1, entry.first_chunk + half, half, remaining};
    stack[top++] = {2 * entry.node, entry.first_chunk, half, remaining};
  }
}

}  // namespace rgbds

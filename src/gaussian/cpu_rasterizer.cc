#include "cpu_rasterizer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "rasterizer_checks.h"
#include "rasterizer_math.h"
#include "rgbds/core/error.h"
#include "view_geometry.h"

namespace rgbds {
namespace {

using raster::PixelRect;
using raster::ProjectedGaussian;

constexpr std::uint32_t kCulledKey = std::numeric_limits<std::uint32_t>::max();
// Radix sort of the 32-bit depth keys in three passes of 11 bits.
constexpr int kRadixBits = 11;
constexpr int kRadixBuckets = 1 << kRadixBits;
// Gaussians ahead that the depth-ordered projection loop prefetches.
constexpr std::size_t kPrefetchDistance = 12;

using View = raster::ViewGeometry<double>;
using Vec3d = raster::Vec3<double>;

Vec3d PositionOf(const GaussianModel& model, std::size_t i) {
  return Vec3d(model.position_x[i], model.position_y[i], model.position_z[i]);
}

raster::ShRow<float> ShRowOf(const GaussianModel& model, std::size_t i) {
  const std::size_t rest = static_cast<std::size_t>(model.sh_coefficients() - 1);
  return raster::ShRow<float>{model.sh_degree(), model.sh_dc.data() + 3 * i,
                              model.sh_rest.data() + 3 * rest * i};
}

// The pixel rectangle of a stored record (false for an empty record); the forward binning, the
// tile loops and the backward slot layout all use this one function.
bool RecordRect(const ProjectedGaussian& g, const raster::TileGrid& grid, PixelRect* rect) {
  return raster::ScreenExtent(g.mean_u, g.mean_v, g.a, g.b, g.log_opacity, grid.width, grid.height,
                              rect);
}

ProjectedGaussian EmptyRecord(std::uint32_t index) {
  ProjectedGaussian g{};
  g.mean_u = g.mean_v = -1e30f;  // off every image: ScreenExtent() rejects it
  g.a = g.b = -0.5f;
  g.model_index = index;
  g.row_min = 1;
  g.row_max = 0;
  return g;
}

// [begin, end) of chunk c of n items in `chunks` equal parts.
std::size_t ChunkBegin(std::size_t n, int chunks, int c) {
  return n * static_cast<std::size_t>(c) / static_cast<std::size_t>(chunks);
}

}  // namespace

CpuRasterizer::CpuRasterizer(const RasterizerOptions& options) : options_(options) {
  options_.Check();
  threads_ = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  workspaces_.resize(static_cast<std::size_t>(threads_));
  for (auto& workspace : workspaces_) workspace.Resize(options_.tile_size);
  histogram_.resize(static_cast<std::size_t>(threads_) * kRadixBuckets);
}

// Two passes over the candidate rows in ascending order, one chunk per thread: the depth key of
// each (a conservative 3-sigma on-screen test culls most off-screen Gaussians), then, behind a
// prefix over the chunks' visible counts, the records of the visible ones in row order. Reading
// the model in row order keeps its arrays streaming; the depth order is applied afterwards to
// the small key arrays (SortRecords) and to the tile lists (BinTiles).
void CpuRasterizer::ProjectCandidates(const GaussianModel& model, const RenderView& view,
                                      const std::uint32_t* rows, std::size_t row_count) {
  const std::size_t n = row_count;
  // [4, n] for the sort: keys, values and their ping-pong copies; until the sort starts, the
  // candidates' keys live in the keys' copy.
  if (scratch_.size() < 4 * n) scratch_.resize(4 * n);
  std::uint32_t* const sort_keys = scratch_.data();
  std::uint32_t* const sort_values = sort_keys + n;
  std::uint32_t* const candidate_keys = sort_values + n;
  if (projected_.size() < n) projected_.resize(n);
  if (tile_rect_.size() < n) tile_rect_.resize(n);
  if (visible_rows_.size() < n) visible_rows_.resize(n);
  const View vp = raster::MakeViewGeometry(view, options_);
  // o >= 1/255 <=> logit >= ln(1 / 254).
  const float min_logit = -5.537334267018537f;
  const double width = grid_.width, height = grid_.height;
  const int ts = grid_.tile_size;
  chunk_visible_.assign(static_cast<std::size_t>(threads_) + 1, 0);

#pragma omp parallel num_threads(threads_)
  {
    const int chunk = omp_get_thread_num();
    const std::size_t begin = ChunkBegin(n, threads_, chunk),
                      end = ChunkBegin(n, threads_, chunk + 1);
    std::size_t chunk_visible = 0;
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t i = rows != nullptr ? rows[k] : k;
      const Vec3d p = raster::ToCamera(vp, PositionOf(model, i));
      std::uint32_t key = kCulledKey;
      if (p.z > vp.near && p.z < vp.far && model.opacity_logit[i] >= min_logit) {
        const double inv_z = 1.0 / p.z;
        const double u = vp.fx * p.x * inv_z + vp.cx, v = vp.fy * p.y * inv_z + vp.cy;
        // Conservative (3.01 sigma + 1 px against the exact 3.003 sigma + 1e-3 px): float exp's
        // 1e-7 relative error cannot cull a Gaussian the exact extent keeps.
        const double extent = 3.01 * std::exp(model.log_radius[i]) * inv_z;
        const double ex = vp.fx * extent + 1.0, ey = vp.fy * extent + 1.0;
        if (u + ex >= 0.0 && u - ex <= width - 1.0 && v + ey >= 0.0 && v - ey <= height - 1.0) {
          const float z = static_cast<float>(p.z);
          std::memcpy(&key, &z, sizeof(key));  // positive floats order like their bits
          ++chunk_visible;
        }
      }
      candidate_keys[k] = key;
    }
    chunk_visible_[static_cast<std::size_t>(chunk) + 1] = chunk_visible;
#pragma omp barrier
#pragma omp single
    for (int c = 0; c < threads_; ++c) chunk_visible_[c + 1] += chunk_visible_[c];
    // implicit barrier

    std::size_t r = chunk_visible_[static_cast<std::size_t>(chunk)];
    for (std::size_t k = begin; k < end; ++k) {
      if (candidate_keys[k] == kCulledKey) continue;
      const std::uint32_t i = rows != nullptr ? rows[k] : static_cast<std::uint32_t>(k);
      visible_rows_[r] = i;
      sort_keys[r] = candidate_keys[k];
      sort_values[r] = static_cast<std::uint32_t>(r);
      tile_rect_[r] = TileRect{1, 0, 1, 0};  // empty unless the record covers a pixel
      const Vec3d mu = PositionOf(model, i);
      raster::ScreenGaussian<double> sg;
      // Radius and log-opacity as every back-end rounds them (rasterizer_math.h); the centre and
      // the extents stay in double.
      double radius = 0.0, log_opacity = 0.0;
      raster::RadiusAndLogOpacity(model.log_radius[i], model.opacity_logit[i], &radius,
                                  &log_opacity);
      if (!raster::ProjectGaussian<double>(vp, raster::ToCamera(vp, mu), radius, log_opacity,
                                           &sg)) {
        projected_[r++] = EmptyRecord(i);
        continue;
      }
      ProjectedGaussian& g = projected_[r];
      g.mean_u = static_cast<float>(sg.mean_u);
      g.mean_v = static_cast<float>(sg.mean_v);
      g.a = static_cast<float>(sg.a);
      g.b = static_cast<float>(sg.b);
      g.log_opacity = static_cast<float>(sg.log_opacity);
      g.depth = static_cast<float>(sg.depth);
      g.model_index = i;
      const Vec3d colour = raster::ShadeColour<double, float>(vp, mu, ShRowOf(model, i));
      for (int c = 0; c < 3; ++c) {
        g.colour[c] = static_cast<float>(colour[c]);
        g.semantic[c] = model.semantic[3 * std::size_t{i} + c];
      }
      PixelRect rect;
      if (!RecordRect(g, grid_, &rect)) {
        g.row_min = 1;
        g.row_max = 0;
      } else {
        g.row_min = static_cast<std::uint16_t>(rect.y0);
        g.row_max = static_cast<std::uint16_t>(rect.y1);
        tile_rect_[r] = TileRect{
            static_cast<std::uint16_t>(rect.x0 / ts), static_cast<std::uint16_t>(rect.x1 / ts),
            static_cast<std::uint16_t>(rect.y0 / ts), static_cast<std::uint16_t>(rect.y1 / ts)};
      }
      ++r;
    }
  }
  visible_ = chunk_visible_[static_cast<std::size_t>(threads_)];
  visible_rows_.resize(visible_);
}

// The M visible records' depth keys radix-sorted with their record indices: stable, so equal
// depths keep record (= model row) order. One parallel region: three LSD passes, each a per-chunk
// histogram, an exclusive prefix over (bucket, chunk) and a stable scatter of each chunk in
// order. Chunk c of bucket b lands after every smaller bucket and after chunks < c of bucket b,
// so the result is the serial stable sort's, whatever the thread count.
void CpuRasterizer::SortRecords(std::size_t row_count) {
  const std::size_t n = visible_;
  std::uint32_t* const keys_in = scratch_.data();  // as ProjectCandidates left them
  std::uint32_t* const values_in = keys_in + row_count;
  std::uint32_t* const keys_tmp = values_in + row_count;
  std::uint32_t* const values_tmp = keys_tmp + row_count;
  std::uint32_t* counts = histogram_.data();  // [threads, buckets]
  const int threads = threads_;

#pragma omp parallel num_threads(threads)
  {
    const int chunk = omp_get_thread_num();
    const std::size_t begin = ChunkBegin(n, threads, chunk),
                      end = ChunkBegin(n, threads, chunk + 1);
    // Each thread's own copies of the ping-pong pointers, swapped alike after every pass.
    std::uint32_t *keys = keys_in, *values = values_in, *keys_out = keys_tmp,
                  *values_out = values_tmp;
    std::uint32_t* count = counts + static_cast<std::size_t>(chunk) * kRadixBuckets;
    for (int pass = 0; pass < 3; ++pass) {
      const int shift = pass * kRadixBits;
      std::fill(count, count + kRadixBuckets, 0u);
      for (std::size_t i = begin; i < end; ++i) ++count[(keys[i] >> shift) & (kRadixBuckets - 1)];
#pragma omp barrier
#pragma omp single
      {
        std::uint32_t sum = 0;
        for (int b = 0; b < kRadixBuckets; ++b) {
          for (int c = 0; c < threads; ++c) {
            std::uint32_t& cell = counts[static_cast<std::size_t>(c) * kRadixBuckets + b];
            const std::uint32_t chunk_count = cell;
            cell = sum;
            sum += chunk_count;
          }
        }
      }  // implicit barrier
      for (std::size_t i = begin; i < end; ++i) {
        const std::uint32_t slot = count[(keys[i] >> shift) & (kRadixBuckets - 1)]++;
        keys_out[slot] = keys[i];
        values_out[slot] = values[i];
      }
#pragma omp barrier
      std::swap(keys, keys_out);
      std::swap(values, values_out);
    }
  }
  // After three (an odd number of) passes the sorted record indices sit in values_tmp.
  depth_order_.assign(values_tmp, values_tmp + n);
}

// Per-tile lists of record indices in depth order: chunk c of the depth order counts its entries
// per tile, an exclusive prefix over (tile, chunk) gives each chunk its cursors, and the chunks
// scatter, so tile t holds chunk 0's entries, then chunk 1's, ..., each in depth order.
void CpuRasterizer::BinTiles() {
  const std::size_t tiles = static_cast<std::size_t>(grid_.tile_count());
  chunk_cursor_.assign(static_cast<std::size_t>(threads_) * tiles, 0u);
  tile_begin_.resize(tiles + 1);
  const std::size_t m = visible_;
  const std::uint32_t* order = depth_order_.data();
  const int tiles_x = grid_.tiles_x;

#pragma omp parallel num_threads(threads_)
  {
    const int chunk = omp_get_thread_num();
    std::uint32_t* cursor = chunk_cursor_.data() + static_cast<std::size_t>(chunk) * tiles;
    const std::size_t begin = ChunkBegin(m, threads_, chunk),
                      end = ChunkBegin(m, threads_, chunk + 1);
    for (std::size_t j = begin; j < end; ++j) {
      if (j + kPrefetchDistance < end)
        __builtin_prefetch(&tile_rect_[order[j + kPrefetchDistance]]);
      const TileRect& rect = tile_rect_[order[j]];
      for (int ty = rect.y0; ty <= rect.y1; ++ty) {
        for (int tx = rect.x0; tx <= rect.x1; ++tx) ++cursor[ty * tiles_x + tx];
      }
    }
#pragma omp barrier
#pragma omp single
    {
      std::uint32_t offset = 0;
      for (std::size_t t = 0; t < tiles; ++t) {
        tile_begin_[t] = offset;
        for (int c = 0; c < threads_; ++c) {
          std::uint32_t& cell = chunk_cursor_[static_cast<std::size_t>(c) * tiles + t];
          const std::uint32_t count = cell;
          cell = offset;
          offset += count;
        }
      }
      tile_begin_[tiles] = offset;
      pairs_ = offset;
      // The sort's buffers are free again (its result is in depth_order_).
      if (scratch_.size() < pairs_) scratch_.resize(pairs_);
    }  // implicit barrier
    std::uint32_t* entries = scratch_.data();
    for (std::size_t j = begin; j < end; ++j) {
      if (j + kPrefetchDistance < end)
        __builtin_prefetch(&tile_rect_[order[j + kPrefetchDistance]]);
      const std::uint32_t record = order[j];
      const TileRect& rect = tile_rect_[record];
      for (int ty = rect.y0; ty <= rect.y1; ++ty) {
        std::uint32_t* row_cursor = cursor + ty * tiles_x;
        for (int tx = rect.x0; tx <= rect.x1; ++tx) entries[row_cursor[tx]++] = record;
      }
    }
  }
}

void CpuRasterizer::OrderWork() {
  work_order_.resize(work_size_.size());
  for (std::size_t u = 0; u < work_order_.size(); ++u) work_order_[u] = static_cast<int>(u);
  std::sort(work_order_.begin(), work_order_.end(), [this](int lhs, int rhs) {
    const std::uint32_t a = work_size_[static_cast<std::size_t>(lhs)],
                        b = work_size_[static_cast<std::size_t>(rhs)];
    return a != b ? a > b : lhs < rhs;
  });
}

void CpuRasterizer::Forward(const GaussianModel& model, const RenderView& view,
                            RenderOutput* output) {
  Run(model, view, nullptr, model.size(), output);
}

void CpuRasterizer::ForwardCandidates(const GaussianModel& model, const RenderView& view,
                                      const std::vector<std::uint32_t>& candidates,
                                      RenderOutput* output) {
  RGBDS_CHECK(candidates.empty() || candidates.back() < model.size(),
              "Rasterizer::ForwardCandidates: candidate row {} is outside the model of {} "
              "Gaussians",
              candidates.empty() ? 0u : candidates.back(), model.size());
  Run(model, view, candidates.data(), candidates.size(), output);
}

void CpuRasterizer::Run(const GaussianModel& model, const RenderView& view,
                        const std::uint32_t* rows, std::size_t count, RenderOutput* output) {
  RGBDS_CHECK(output != nullptr, "Rasterizer::Forward: output is null");
  view.camera.Check("rasterizer view");
  CheckModel(model);
  const int width = view.camera.width(), height = view.camera.height();
  RGBDS_CHECK(height <= 65535, "rasterizer image height is {}, expected at most 65535", height);
  grid_.width = width;
  grid_.height = height;
  grid_.tile_size = options_.tile_size;
  grid_.tiles_x = (width + options_.tile_size - 1) / options_.tile_size;
  grid_.tiles_y = (height + options_.tile_size - 1) / options_.tile_size;

  ProjectCandidates(model, view, rows, count);
  SortRecords(count);
  BinTiles();

  // Every tile writes every one of its pixels, and the tiles cover the image, so the outputs are
  // only sized here, not filled (filling them cost ~1 ms at 640x480).
  output->rgb.Resize(width, height, 3);
  output->depth.Resize(width, height, 1);
  output->alpha.Resize(width, height, 1);
  output->semantic.Resize(width, height, 3);
  output->contributors.resize(static_cast<std::size_t>(width) * height);
  final_transmittance_.resize(static_cast<std::size_t>(width) * height);
  last_end_.resize(static_cast<std::size_t>(width) * height);

  raster::FrameView frame;
  frame.grid = grid_;
  frame.gaussians = projected_.data();
  frame.tile_begin = tile_begin_.data();
  frame.tile_entries = scratch_.data();
  for (int c = 0; c < 3; ++c) frame.background[c] = options_.background[c];
  raster::ForwardTargets targets;
  for (int c = 0; c < 3; ++c) {
    targets.rgb[c] = output->rgb.plane(c);
    targets.semantic[c] = output->semantic.plane(c);
  }
  targets.depth = output->depth.plane(0);
  targets.alpha = output->alpha.plane(0);
  targets.contributors = output->contributors.data();
  targets.final_transmittance = final_transmittance_.data();
  targets.last_end = last_end_.data();

  std::uint64_t evaluations = 0, contributions = 0;
  const int tiles = grid_.tile_count();
  // Each tile writes only its own pixels, so the order the tiles run in changes no result.
  work_size_.resize(static_cast<std::size_t>(tiles));
  for (int tile = 0; tile < tiles; ++tile)
    work_size_[tile] = tile_begin_[tile + 1] - tile_begin_[tile];
  OrderWork();
#pragma omp parallel num_threads(threads_) reduction(+ : evaluations, contributions)
  {
    raster::TileWorkspace& workspace = workspaces_[static_cast<std::size_t>(omp_get_thread_num())];
    raster::TileCounters counters;
#pragma omp for schedule(dynamic, 1)
    for (int unit = 0; unit < tiles; ++unit) {
      raster::ForwardTile(frame, work_order_[unit], &workspace, targets, &counters);
    }
    evaluations += counters.evaluations;
    contributions += counters.contributions;
  }

  forward_model_ = &model;
  forward_size_ = model.size();
  stats_.gaussians = model.size();
  stats_.visible_gaussians = visible_;
  stats_.tile_pairs = pairs_;
  stats_.forward_pixel_evaluations = evaluations;
  stats_.forward_contributions = contributions;
  stats_.threads = threads_;
  UpdateMemoryStats();
}

void CpuRasterizer::Backward(const GaussianModel& model, const RenderView& view,
                             const RenderOutput& output,
                             const RenderOutputGradients& output_gradients,
                             GaussianGradients* gradients) {
  RGBDS_CHECK(gradients != nullptr, "Rasterizer::Backward: gradients is null");
  RGBDS_CHECK(forward_model_ == &model && forward_size_ == model.size() &&
                  grid_.width == view.camera.width() && grid_.height == view.camera.height(),
              "Rasterizer::Backward must follow Forward() of the same model and view");
  CheckGradients(model, *gradients);
  const int width = grid_.width, height = grid_.height;
  CheckGradientImage(output_gradients.rgb, 3, "rgb", width, height);
  CheckGradientImage(output_gradients.depth, 1, "depth", width, height);
  CheckGradientImage(output_gradients.alpha, 1, "alpha", width, height);
  CheckGradientImage(output_gradients.semantic, 3, "semantic", width, height);

  // Bands of tile rows: the unit of work and of gradient accumulation. Two tile rows per band
  // where there are enough rows for load balance; a Gaussian crossing a band edge gets a slot in
  // each band it touches.
  const int ts = grid_.tile_size;
  const int band_rows = std::max(1, std::min(2, grid_.tiles_y / 8));
  const int bands = (grid_.tiles_y + band_rows - 1) / band_rows;
  const std::size_t m = visible_;
  slot_base_.resize(m);
  chunk_slots_.assign(static_cast<std::size_t>(threads_) + 1, 0);
  auto band_range = [&](std::size_t j, int* band_min, int* band_max) {
    const ProjectedGaussian& g = projected_[j];
    if (g.row_min > g.row_max) return false;
    *band_min = g.row_min / ts / band_rows;
    *band_max = g.row_max / ts / band_rows;
    return true;
  };
#pragma omp parallel num_threads(threads_)
  {
    const int chunk = omp_get_thread_num();
    const std::size_t begin = ChunkBegin(m, threads_, chunk),
                      end = ChunkBegin(m, threads_, chunk + 1);
    std::size_t count = 0;
    int band_min = 0, band_max = 0;
    for (std::size_t j = begin; j < end; ++j) {
      if (band_range(j, &band_min, &band_max))
        count += static_cast<std::size_t>(band_max - band_min + 1);
    }
    chunk_slots_[static_cast<std::size_t>(chunk) + 1] = count;
#pragma omp barrier
#pragma omp single
    for (int c = 0; c < threads_; ++c) chunk_slots_[c + 1] += chunk_slots_[c];
    std::size_t slot = chunk_slots_[static_cast<std::size_t>(chunk)];
    for (std::size_t j = begin; j < end; ++j) {
      if (!band_range(j, &band_min, &band_max)) {
        slot_base_[j] = 0;
        continue;
      }
      slot_base_[j] = static_cast<std::int32_t>(slot) - band_min;
      slot += static_cast<std::size_t>(band_max - band_min + 1);
    }
  }
  const std::size_t slot_count = chunk_slots_[static_cast<std::size_t>(threads_)];
  slots_.resize(slot_count * raster::kSlotFields);

  raster::FrameView frame;
  frame.grid = grid_;
  frame.gaussians = projected_.data();
  frame.tile_begin = tile_begin_.data();
  frame.tile_entries = scratch_.data();
  for (int c = 0; c < 3; ++c) frame.background[c] = options_.background[c];
  auto plane = [](const FloatImage& image, int c) -> const float* {
    return image.empty() ? nullptr : image.plane(c);
  };
  raster::OutputGradientPlanes planes;
  for (int c = 0; c < 3; ++c) {
    planes.rgb[c] = plane(output_gradients.rgb, c);
    planes.semantic[c] = plane(output_gradients.semantic, c);
  }
  planes.depth = plane(output_gradients.depth, 0);
  planes.alpha = plane(output_gradients.alpha, 0);

  const View vp = raster::MakeViewGeometry(view, options_);
  const int coefficients = model.sh_coefficients();
  std::uint64_t evaluations = 0;
  // A band writes only its own slots, so the order the bands run in changes no result.
  work_size_.assign(static_cast<std::size_t>(bands), 0u);
  for (int tile = 0; tile < grid_.tile_count(); ++tile) {
    work_size_[tile / grid_.tiles_x / band_rows] += tile_begin_[tile + 1] - tile_begin_[tile];
  }
  OrderWork();

#pragma omp parallel num_threads(threads_) reduction(+ : evaluations)
  {
    raster::TileWorkspace& workspace = workspaces_[static_cast<std::size_t>(omp_get_thread_num())];
    raster::TileCounters counters;
#pragma omp for schedule(static)
    for (std::size_t s = 0; s < slots_.size(); ++s) slots_[s] = 0.0f;
#pragma omp for schedule(dynamic, 1)
    for (int unit = 0; unit < bands; ++unit) {
      const int band = work_order_[unit];
      const int ty_end = std::min(grid_.tiles_y, (band + 1) * band_rows);
      for (int ty = band * band_rows; ty < ty_end; ++ty) {
        for (int tx = 0; tx < grid_.tiles_x; ++tx) {
          raster::BackwardTile(frame, ty * grid_.tiles_x + tx, band, final_transmittance_.data(),
                               last_end_.data(), planes, slot_base_.data(), slots_.data(),
                               &workspace, &counters);
        }
      }
    }
    evaluations += counters.evaluations;

    // Chain the screen-space gradients of each visible Gaussian to its parameters; each Gaussian
    // is written by one iteration, so no two threads touch the same output. The records are in
    // model-row order, so the parameter and gradient arrays, the records and their slots are all
    // read and written in ascending order.
#pragma omp for schedule(static)
    for (std::size_t j = 0; j < m; ++j) {
      const ProjectedGaussian& g = projected_[j];
      int band_min = 0, band_max = 0;
      if (!band_range(j, &band_min, &band_max)) continue;
      double d[raster::kSlotFields] = {};
      for (int band = band_min; band <= band_max; ++band) {
        const float* slot =
            slots_.data() + static_cast<std::size_t>(slot_base_[j] + band) * raster::kSlotFields;
        for (int f = 0; f < raster::kSlotFields; ++f) d[f] += slot[f];
      }
      const std::uint32_t i = g.model_index;
      raster::ScreenGradient<double> screen;
      screen.mean_u = d[raster::kSlotMeanU];
      screen.mean_v = d[raster::kSlotMeanV];
      screen.log_scale = d[raster::kSlotLogScale];
      screen.log_opacity = d[raster::kSlotLogOpacity];
      screen.depth = d[raster::kSlotDepth];
      for (int c = 0; c < 3; ++c) {
        screen.colour[c] = d[raster::kSlotColour + c];
        screen.semantic[c] = d[raster::kSlotSemantic + c];
      }
      float* d_sh_rest =
          gradients->sh_rest.data() + 3 * static_cast<std::size_t>(coefficients - 1) * i;
      const raster::ParameterGradient<double> chained = raster::ChainToParameters<double, float>(
          vp, PositionOf(model, i), model.opacity_logit[i], ShRowOf(model, i), screen, d_sh_rest);
      gradients->position_x[i] += static_cast<float>(chained.position.x);
      gradients->position_y[i] += static_cast<float>(chained.position.y);
      gradients->position_z[i] += static_cast<float>(chained.position.z);
      gradients->log_radius[i] += static_cast<float>(chained.log_radius);
      gradients->opacity_logit[i] += static_cast<float>(chained.opacity_logit);
      gradients->contribution[i] += static_cast<float>(d[raster::kSlotWeight]);
      for (int c = 0; c < 3; ++c) {
        gradients->sh_dc[3 * i + c] += static_cast<float>(chained.sh_dc[c]);
        gradients->semantic[3 * i + c] += static_cast<float>(chained.semantic[c]);
      }
    }
  }
  gradients->AddRows(visible_rows_);
  gradients->has_contribution = true;
  stats_.backward_pixel_evaluations = evaluations;
  UpdateMemoryStats();
}

void CpuRasterizer::UpdateMemoryStats() {
  stats_.forward_working_bytes =
      projected_.capacity() * sizeof(ProjectedGaussian) +
      scratch_.capacity() * sizeof(std::uint32_t) + tile_begin_.capacity() * sizeof(std::uint32_t) +
      chunk_cursor_.capacity() * sizeof(std::uint32_t) +
      visible_rows_.capacity() * sizeof(std::uint32_t) + tile_rect_.capacity() * sizeof(TileRect) +
      depth_order_.capacity() * sizeof(std::uint32_t);
  stats_.backward_working_bytes =
      slot_base_.capacity() * sizeof(std::int32_t) + slots_.capacity() * sizeof(float);
  stats_.per_pixel_working_bytes = final_transmittance_.capacity() * sizeof(float) +
                                   last_end_.capacity() * sizeof(std::uint32_t);
}

std::unique_ptr<Rasterizer> MakeCpuRasterizer(const RasterizerOptions& options) {
  return std::make_unique<CpuRasterizer>(options);
}

}  // namespace rgbds

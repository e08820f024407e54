// Projection, culling and tile binning of the CUDA rasterizer: one thread per Gaussian projects it
// in double (as the CPU back-end does) into a ProjectedRecord and counts the tiles its pixel
// rectangle meets; an inclusive scan gives each Gaussian its slots, a second pass writes one
// (tile << 32 | depth bits, Gaussian) pair per tile, and CUB's stable radix sort orders the pairs
// by tile, then depth, then Gaussian index (the CPU's per-tile order, ties included).
#include <cub/cub.cuh>

#include "raster_device.cuh"

namespace rgbds::cuda {
namespace {

constexpr int kBlock = 256;

__global__ void ProjectKernel(DeviceModelView model, RasterView view,
                              ProjectedRecord* records,      // [N]
                              std::uint32_t* tiles_touched,  // [N]
                              std::uint32_t* visible) {      // [1]
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= model.count) return;
  ProjectedRecord g{};
  g.row_min = 1;
  g.row_max = 0;
  std::uint32_t touched = 0;
  const raster::ViewGeometry<double>& geometry = view.geometry;
  const raster::Vec3<double> mu(model.position_x[i], model.position_y[i], model.position_z[i]);
  // o >= 1/255 <=> logit >= ln(1 / 254): the CPU back-end's pre-cull, then ProjectGaussian's own
  // tests.
  const float logit = model.opacity_logit[i];
  double radius = 0.0, log_opacity = 0.0;
  raster::RadiusAndLogOpacity(model.log_radius[i], logit, &radius, &log_opacity);
  raster::ScreenGaussian<double> sg;
  if (logit >= -5.537334267018537f &&
      raster::ProjectGaussian<double>(geometry, raster::ToCamera(geometry, mu), radius, log_opacity,
                                      &sg)) {
    g.mean_u = static_cast<float>(sg.mean_u);
    g.mean_v = static_cast<float>(sg.mean_v);
    g.a = static_cast<float>(sg.a);
    g.b = static_cast<float>(sg.b);
    g.log_opacity = static_cast<float>(sg.log_opacity);
    g.depth = static_cast<float>(sg.depth);
    const int coefficients = (model.sh_degree + 1) * (model.sh_degree + 1);
    const raster::ShRow<float> sh{model.sh_degree, model.sh_dc + 3 * static_cast<std::size_t>(i),
                                  model.sh_rest + 3 * static_cast<std::size_t>(coefficients - 1) *
                                                      static_cast<std::size_t>(i)};
    const raster::Vec3<double> colour = raster::ShadeColour<double, float>(geometry, mu, sh);
    for (int c = 0; c < 3; ++c) {
      g.colour[c] = static_cast<float>(colour[c]);
      g.semantic[c] = model.semantic[3 * static_cast<std::size_t>(i) + c];
    }
    raster::PixelRect rect;
    if (device::RecordRect(g, view.width, view.height, &rect)) {
      g.row_min = rect.y0;
      g.row_max = rect.y1;
      g.column_min = rect.x0;
      g.column_max = rect.x1;
      touched = static_cast<std::uint32_t>((rect.y1 / kCudaTileSize - rect.y0 / kCudaTileSize + 1) *
                                           (rect.x1 / kCudaTileSize - rect.x0 / kCudaTileSize + 1));
    }
  }
  records[i] = g;
  tiles_touched[i] = touched;
  if (touched > 0) atomicAdd(visible, 1u);
}

__global__ void DuplicateKernel(int count, const ProjectedRecord* records,  // [N]
                                const std::uint32_t* tile_offsets,          // [N] inclusive
                                int tiles_x,
                                std::uint64_t* keys,      // [pairs]
                                std::uint32_t* values) {  // [pairs]
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= count) return;
  std::uint32_t slot = i == 0 ? 0u : tile_offsets[i - 1];
  if (slot == tile_offsets[i]) return;  // touches no tile
  // The rectangle ProjectKernel counted the tiles of (stored, so the count and the pairs agree).
  const ProjectedRecord g = records[i];
  const std::uint64_t depth_bits = static_cast<std::uint32_t>(raster::FloatBits(g.depth));
  for (int ty = g.row_min / kCudaTileSize; ty <= g.row_max / kCudaTileSize; ++ty) {
    for (int tx = g.column_min / kCudaTileSize; tx <= g.column_max / kCudaTileSize; ++tx) {
      keys[slot] = (static_cast<std::uint64_t>(ty * tiles_x + tx) << 32) | depth_bits;
      values[slot] = static_cast<std::uint32_t>(i);
      ++slot;
    }
  }
}

// ranges[2 t], ranges[2 t + 1]: [begin, end) of tile t in the sorted pairs (zero-filled first, so
// a tile without pairs is empty).
__global__ void TileRangesKernel(std::uint32_t pairs, const std::uint64_t* sorted_keys,  // [pairs]
                                 std::uint32_t* ranges) {  // [tiles, 2]
  const std::uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= pairs) return;
  const std::uint32_t tile = static_cast<std::uint32_t>(sorted_keys[k] >> 32);
  if (k == 0) {
    ranges[2 * tile] = 0;
  } else {
    const std::uint32_t previous = static_cast<std::uint32_t>(sorted_keys[k - 1] >> 32);
    if (previous != tile) {
      ranges[2 * previous + 1] = k;
      ranges[2 * tile] = k;
    }
  }
  if (k == pairs - 1) ranges[2 * tile + 1] = pairs;
}

int BitsFor(std::uint32_t value) {
  int bits = 1;
  while (bits < 32 && (value >> bits) != 0) ++bits;
  return bits;
}

}  // namespace

void RasterizerState::ProjectAndBin(const DeviceModelView& model, const RasterView& view) {
  const int n = model.count;
  width_ = view.width;
  height_ = view.height;
  tiles_x_ = device::DivideUp(width_, kCudaTileSize);
  tiles_y_ = device::DivideUp(height_, kCudaTileSize);
  const std::uint32_t tiles = static_cast<std::uint32_t>(tiles_x_) * tiles_y_;
  model_count_ = n;
  records_.Resize(static_cast<std::size_t>(n));
  tiles_touched_.Resize(static_cast<std::size_t>(n));
  tile_offsets_.Resize(static_cast<std::size_t>(n));
  visible_counter_.Resize(1);
  visible_counter_.Zero();
  tile_ranges_.Resize(2 * static_cast<std::size_t>(tiles));
  tile_ranges_.Zero();
  counts_ = {};
  if (n == 0) return;

  ProjectKernel<<<device::DivideUp(n, kBlock), kBlock>>>(
      model, view, records_.data(), tiles_touched_.data(), visible_counter_.data());
  CheckLaunch("ProjectKernel");
  std::size_t scan_bytes = 0;
  CheckCuda(cub::DeviceScan::InclusiveSum(nullptr, scan_bytes, tiles_touched_.data(),
                                          tile_offsets_.data(), n),
            "cub::DeviceScan::InclusiveSum (size)");
  if (cub_scratch_.size() < scan_bytes) cub_scratch_.Resize(scan_bytes);
  CheckCuda(cub::DeviceScan::InclusiveSum(cub_scratch_.data(), scan_bytes, tiles_touched_.data(),
                                          tile_offsets_.data(), n),
            "cub::DeviceScan::InclusiveSum");
  // The one synchronisation of the forward pass: the number of pairs sizes the sort.
  std::uint32_t totals[2] = {0, 0};
  CopyToHost(&totals[0], tile_offsets_.data() + (n - 1), sizeof(std::uint32_t));
  CopyToHost(&totals[1], visible_counter_.data(), sizeof(std::uint32_t));
  counts_.pairs = totals[0];
  counts_.visible = totals[1];
  if (counts_.pairs == 0) return;

  keys_.Resize(counts_.pairs);
  sorted_keys_.Resize(counts_.pairs);
  values_.Resize(counts_.pairs);
  sorted_values_.Resize(counts_.pairs);
  DuplicateKernel<<<device::DivideUp(n, kBlock), kBlock>>>(n, records_.data(), tile_offsets_.data(),
                                                           tiles_x_, keys_.data(), values_.data());
  CheckLaunch("DuplicateKernel");
  const int pairs = static_cast<int>(counts_.pairs);
  const int end_bit = 32 + BitsFor(tiles);
  std::size_t sort_bytes = 0;
  CheckCuda(
      cub::DeviceRadixSort::SortPairs(nullptr, sort_bytes, keys_.data(), sorted_keys_.data(),
                                      values_.data(), sorted_values_.data(), pairs, 0, end_bit),
      "cub::DeviceRadixSort::SortPairs (size)");
  if (cub_scratch_.size() < sort_bytes) cub_scratch_.Resize(sort_bytes);
  CheckCuda(cub::DeviceRadixSort::SortPairs(cub_scratch_.data(), sort_bytes, keys_.data(),
                                            sorted_keys_.data(), values_.data(),
                                            sorted_values_.data(), pairs, 0, end_bit),
            "cub::DeviceRadixSort::SortPairs");
  TileRangesKernel<<<device::DivideUp(pairs, kBlock), kBlock>>>(
      static_cast<std::uint32_t>(pairs), sorted_keys_.data(), tile_ranges_.data());
  CheckLaunch("TileRangesKernel");
}

std::size_t RasterizerState::working_bytes() const {
  return records_.capacity() * sizeof(ProjectedRecord) +
         (tiles_touched_.capacity() + tile_offsets_.capacity() + values_.capacity() +
          sorted_values_.capacity() + tile_ranges_.capacity() + last_end_.capacity()) *
             sizeof(std::uint32_t) +
         (keys_.capacity() + sorted_keys_.capacity()) * sizeof(std::uint64_t) +
         cub_scratch_.capacity() + final_transmittance_.capacity() * sizeof(float) +
         screen_sums_.capacity() * sizeof(float);
}

}  // namespace rgbds::cuda

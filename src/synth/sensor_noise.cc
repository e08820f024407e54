#include "sensor_noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <omp.h>

#include "hash.h"

namespace rgbds::synth {
namespace {

constexpr double kMaxRange = 4.0;           // metres
constexpr double kGrazingStart = 75.0;      // degrees: holes start to appear
constexpr double kGrazingFull = 85.0;       // degrees: no depth at all
constexpr double kImageSigma = 2.0;         // 8-bit levels
constexpr double kEdgeJumpAbsolute = 0.02;  // metres
constexpr double kEdgeJumpRelative = 0.02;  // of the depth
constexpr int kMinBlobs = 2;
constexpr int kMaxBlobs = 5;

// Independent streams of random numbers per pixel.
enum Stream : std::uint64_t {
  kGaussianPairA = 1,  // and 2: depth noise and the red channel's noise
  kGaussianPairB = 3,  // and 4: green and blue
  kGrazingDrop = 5,
  kEdgeDilation = 6,
  kBlobs = 7,
};

struct Blob {
  double center_u, center_v, radius_u, radius_v;
};

// True when this pixel lies on the far side of a depth jump to a neighbour at `distance` pixels.
bool BehindEdge(const cv::Mat& depth, int u, int v, int distance) {
  const float z = depth.at<float>(v, u);
  const double threshold = kEdgeJumpAbsolute + kEdgeJumpRelative * z;
  const int offsets[4][2] = {{distance, 0}, {-distance, 0}, {0, distance}, {0, -distance}};
  for (const auto& offset : offsets) {
    const int nu = u + offset[0];
    const int nv = v + offset[1];
    if (nu < 0 || nv < 0 || nu >= depth.cols || nv >= depth.rows) continue;
    if (z - depth.at<float>(nv, nu) > threshold) return true;
  }
  return false;
}

}  // namespace

double AxialDepthSigma(double depth) {
  const double offset = depth - 0.4;
  return 0.0012 + 0.0019 * offset * offset;
}

void ApplySensorNoise(std::uint64_t seed, int frame_index, int threads, RenderedFrame* frame) {
  const std::uint64_t noise_seed = Hash(seed, 0x6e6f697365ULL);  // apart from the scene's seed
  const std::uint64_t frame_key = static_cast<std::uint64_t>(frame_index);
  const int width = frame->depth.cols;
  const int height = frame->depth.rows;

  std::vector<Blob> blobs;
  const int blob_count = kMinBlobs + static_cast<int>(Hash(noise_seed, frame_key, kBlobs) %
                                                      (kMaxBlobs - kMinBlobs + 1));
  for (int b = 0; b < blob_count; ++b) {
    const auto uniform = [&](int k) {
      return ToUnitDouble(
          Hash(noise_seed, frame_key, kBlobs, static_cast<std::uint64_t>(4 * b + k)));
    };
    blobs.push_back({uniform(0) * width, uniform(1) * height, (0.01 + 0.03 * uniform(2)) * width,
                     (0.01 + 0.03 * uniform(3)) * width});
  }

  const cv::Mat clean_depth = frame->depth.clone();
  const double cos_grazing_start = std::cos(kGrazingStart * 3.14159265358979323846 / 180.0);
  const int thread_count = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(static) num_threads(thread_count)
  for (int v = 0; v < height; ++v) {
    float* depth_row = frame->depth.ptr<float>(v);
    const float* incidence_row = frame->incidence.ptr<float>(v);
    cv::Vec3b* rgb_row = frame->rgb.ptr<cv::Vec3b>(v);
    for (int u = 0; u < width; ++u) {
      const std::uint64_t pixel = static_cast<std::uint64_t>(v) * width + u;
      const auto random = [&](std::uint64_t stream) {
        return Hash(noise_seed, frame_key, pixel, stream);
      };
      const double z = clean_depth.at<float>(v, u);
      bool missing = z > kMaxRange;
      if (!missing && incidence_row[u] < cos_grazing_start) {
        const double angle = std::acos(std::clamp<double>(incidence_row[u], 0.0, 1.0)) * 180.0 /
                             3.14159265358979323846;
        const double drop_probability = (angle - kGrazingStart) / (kGrazingFull - kGrazingStart);
        missing = ToUnitDouble(random(kGrazingDrop)) < drop_probability;
      }
      if (!missing) {
        missing = BehindEdge(clean_depth, u, v, 1) ||
                  (ToUnitDouble(random(kEdgeDilation)) < 0.5 && BehindEdge(clean_depth, u, v, 2));
      }
      for (const Blob& blob : blobs) {
        if (missing) break;
        const double du = (u - blob.center_u) / blob.radius_u;
        const double dv = (v - blob.center_v) / blob.radius_v;
        missing = du * du + dv * dv < 1.0;
      }
      const NormalPair a = ToStandardNormalPair(random(kGaussianPairA), random(kGaussianPairA + 1));
      const NormalPair b = ToStandardNormalPair(random(kGaussianPairB), random(kGaussianPairB + 1));
      depth_row[u] = missing ? 0.0f : static_cast<float>(z + AxialDepthSigma(z) * a.first);
      const double colour_noise[3] = {a.second, b.first, b.second};
      for (int c = 0; c < 3; ++c) {
        const double noisy = rgb_row[u][c] + kImageSigma * colour_noise[c];
        rgb_row[u][c] = static_cast<std::uint8_t>(std::clamp(noisy + 0.5, 0.0, 255.0));
      }
    }
  }
}

}  // namespace rgbds::synth

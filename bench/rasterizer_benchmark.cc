// Figures of the CPU Gaussian rasterizer on a scene seeded from a synthetic RGB-D keyframe:
// forward and backward time at 640x480 and the pyramid's 1/2 and 1/4 levels, (Gaussian, pixel)
// evaluations per second, threads and working memory per Gaussian.
//
//   build-rast/bench/rgbds_rasterizer_benchmark [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <omp.h>

#include <cmath>
#include <map>
#include <memory>
#include <string>

#include "rgbds/gaussian/rasterizer.h"
#include "synthetic_frame.h"

namespace rgbds {
namespace {

struct BenchScene {
  GaussianModel model;
  PinholeCamera camera;
  Pose T_cam_world;
};

// Back-projects every `every`-th pixel (raster order) of frame 0 with depth: one Gaussian each,
// radius = its share of the pixel footprint (sigma ~ 0.75 sqrt(every) pixels), colour from the
// image, opacity 0.8.
BenchScene SeedScene(int every, int sh_degree) {
  const bench::SyntheticFrame synthetic = bench::LoadSyntheticFrame0("rasterizer_benchmark");
  const FrameData& frame = synthetic.frame;

  BenchScene scene{GaussianModel(sh_degree), synthetic.camera, frame.T_world_cam->inverse()};
  const PinholeCamera& camera = synthetic.camera;
  const double spacing = std::sqrt(static_cast<double>(every));
  const int rest = scene.model.sh_coefficients() - 1;
  for (int y = 0; y < camera.height(); ++y) {
    for (int x = 0; x < camera.width(); ++x) {
      if ((y * camera.width() + x) % every != 0) continue;
      const float depth = frame.depth.at<float>(y, x);
      if (!(depth > 0.0f)) continue;
      const std::size_t i = scene.model.Append(1);
      const Eigen::Vector3d p_world =
          *frame.T_world_cam * camera.BackProject(Eigen::Vector2d(x, y), depth);
      scene.model.position_x[i] = static_cast<float>(p_world.x());
      scene.model.position_y[i] = static_cast<float>(p_world.y());
      scene.model.position_z[i] = static_cast<float>(p_world.z());
      scene.model.log_radius[i] =
          static_cast<float>(std::log(depth / camera.fx() * spacing * 0.75));
      scene.model.opacity_logit[i] = std::log(0.8f / 0.2f);
      const cv::Vec3b rgb = frame.rgb.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) {
        scene.model.sh_dc[3 * i + c] = (rgb[c] / 255.0f - 0.5f) / kShC0;
        scene.model.semantic[3 * i + c] =
            frame.semantic_rgb.empty() ? 0.5f : frame.semantic_rgb.at<cv::Vec3b>(y, x)[c] / 255.0f;
        for (int k = 0; k < rest; ++k) scene.model.sh_rest[(3 * i + c) * rest + k] = 0.01f * k;
      }
    }
  }
  return scene;
}

const BenchScene& Scene(int every, int sh_degree) {
  // Built once per configuration: seeding renders a synthetic frame (seconds).
  static std::map<std::pair<int, int>, std::unique_ptr<BenchScene>> scenes;
  auto& scene = scenes[{every, sh_degree}];
  if (!scene) scene = std::make_unique<BenchScene>(SeedScene(every, sh_degree));
  return *scene;
}

RenderOutputGradients MakeOutputGradients(int width, int height) {
  RenderOutputGradients g;
  g.rgb = FloatImage(width, height, 3);
  g.depth = FloatImage(width, height, 1);
  g.alpha = FloatImage(width, height, 1);
  g.semantic = FloatImage(width, height, 3);
  std::size_t k = 0;
  for (FloatImage* image : {&g.rgb, &g.depth, &g.alpha, &g.semantic}) {
    for (float& w : image->data)
      w = static_cast<float>((k++ * 2654435761u) % 2001) / 1000.0f - 1.0f;
  }
  return g;
}

void SetCounters(benchmark::State& state, const Rasterizer& rasterizer, bool forward) {
  const RasterizerStats s = rasterizer.stats();
  const double n = static_cast<double>(s.gaussians);
  const double evaluations =
      static_cast<double>(forward ? s.forward_pixel_evaluations : s.backward_pixel_evaluations);
  state.counters["pairs_per_s"] =
      benchmark::Counter(evaluations, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pairs"] = evaluations;
  state.counters["composited"] = static_cast<double>(s.forward_contributions);
  state.counters["gaussians"] = n;
  state.counters["visible"] = static_cast<double>(s.visible_gaussians);
  state.counters["tiles_per_gaussian"] = static_cast<double>(s.tile_pairs) / n;
  state.counters["fwd_bytes_per_gaussian"] = static_cast<double>(s.forward_working_bytes) / n;
  state.counters["bwd_bytes_per_gaussian"] = static_cast<double>(s.backward_working_bytes) / n;
  state.counters["threads"] = s.threads;
}

// Arguments: pyramid level, every-th pixel seeded, SH degree, threads (0 = OpenMP's default).
std::unique_ptr<Rasterizer> MakeRasterizer(const benchmark::State& state) {
  RasterizerOptions options;
  options.threads = static_cast<int>(state.range(3));
  return MakeCpuRasterizer(options);
}

void BM_Forward(benchmark::State& state) {
  const BenchScene& scene =
      Scene(static_cast<int>(state.range(1)), static_cast<int>(state.range(2)));
  RenderView view{scene.camera.PyramidLevel(static_cast<int>(state.range(0))), scene.T_cam_world};
  auto rasterizer = MakeRasterizer(state);
  RenderOutput output;
  rasterizer->Forward(scene.model, view, &output);  // warm-up: sizes every buffer
  for (auto _ : state) {
    rasterizer->Forward(scene.model, view, &output);
    benchmark::DoNotOptimize(output.rgb.data.data());
  }
  SetCounters(state, *rasterizer, true);
}

void BM_Backward(benchmark::State& state) {
  const BenchScene& scene =
      Scene(static_cast<int>(state.range(1)), static_cast<int>(state.range(2)));
  RenderView view{scene.camera.PyramidLevel(static_cast<int>(state.range(0))), scene.T_cam_world};
  auto rasterizer = MakeRasterizer(state);
  RenderOutput output;
  rasterizer->Forward(scene.model, view, &output);
  const RenderOutputGradients output_gradients =
      MakeOutputGradients(view.camera.width(), view.camera.height());
  GaussianGradients gradients;
  gradients.ResetFor(scene.model);
  rasterizer->Backward(scene.model, view, output, output_gradients, &gradients);
  for (auto _ : state) {
    rasterizer->Backward(scene.model, view, output, output_gradients, &gradients);
    benchmark::DoNotOptimize(gradients.position_x.data());
  }
  SetCounters(state, *rasterizer, false);
}

void BM_ForwardBackward(benchmark::State& state) {
  const BenchScene& scene =
      Scene(static_cast<int>(state.range(1)), static_cast<int>(state.range(2)));
  RenderView view{scene.camera.PyramidLevel(static_cast<int>(state.range(0))), scene.T_cam_world};
  auto rasterizer = MakeRasterizer(state);
  RenderOutput output;
  const RenderOutputGradients output_gradients =
      MakeOutputGradients(view.camera.width(), view.camera.height());
  GaussianGradients gradients;
  gradients.ResetFor(scene.model);
  rasterizer->Forward(scene.model, view, &output);
  rasterizer->Backward(scene.model, view, output, output_gradients, &gradients);
  for (auto _ : state) {
    rasterizer->Forward(scene.model, view, &output);
    rasterizer->Backward(scene.model, view, output, output_gradients, &gradients);
    benchmark::DoNotOptimize(gradients.position_x.data());
  }
  SetCounters(state, *rasterizer, true);
}

// ~102k Gaussians (every 3rd pixel) at levels 0, 1, 2; ~77k (every 4th) at 640x480.
// Args {level, pixel stride, SH degree, threads (0 = all)}; BM_Forward and BM_Backward share them:
// levels 0-2 at SH degree 0, then level 0 at SH degree 3 and on one thread.
void SingleDirectionCases(benchmark::internal::Benchmark* benchmark) {
  benchmark->Args({0, 3, 0, 0})
      ->Args({1, 3, 0, 0})
      ->Args({2, 3, 0, 0})
      ->Args({0, 3, 3, 0})
      ->Args({0, 3, 0, 1})
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
}
BENCHMARK(BM_Forward)->Apply(SingleDirectionCases);
BENCHMARK(BM_Backward)->Apply(SingleDirectionCases);
BENCHMARK(BM_ForwardBackward)
    ->Args({0, 4, 0, 0})
    ->Args({0, 4, 3, 0})
    ->Args({0, 4, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace rgbds

BENCHMARK_MAIN();

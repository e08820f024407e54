// Figures of one mapping iteration's non-rasterizer work at 640x480: the SSIM loss and its
// gradient, the whole tightly coupled loss, the keyframe pyramid, and an Adam step.
//
//   build/bench/rgbds_training_benchmark --benchmark_repetitions=3
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/image_pyramid.h"
#include "rgbds/gaussian/losses.h"

namespace rgbds {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;

FloatImage RandomImage(int channels, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  FloatImage image(kWidth, kHeight, channels);
  for (float& value : image.data) value = unit(random);
  return image;
}

// Args: {with gradient (0/1), threads}.
void BM_Ssim(benchmark::State& state) {
  const FloatImage rendered = RandomImage(3, 1);
  const FloatImage target = RandomImage(3, 2);
  FloatImage gradient(kWidth, kHeight, 3);
  SsimEvaluator ssim(static_cast<int>(state.range(1)));
  const float gradient_weight = state.range(0) != 0 ? 1.0f : 0.0f;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ssim.Evaluate(rendered, target, gradient_weight, &gradient));
  }
}
BENCHMARK(BM_Ssim)
    ->ArgNames({"gradient", "threads"})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Args({1, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TrainingLoss(benchmark::State& state) {
  RenderOutput rendered;
  rendered.rgb = RandomImage(3, 1);
  rendered.depth = RandomImage(1, 3);
  rendered.semantic = RandomImage(3, 4);
  const FloatImage target_rgb = RandomImage(3, 5);
  const FloatImage target_depth = RandomImage(1, 6);
  const FloatImage target_semantic = RandomImage(3, 7);
  TrainingLoss loss;
  RenderOutputGradients gradients;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        loss.Evaluate(rendered, target_rgb, target_depth, target_semantic, &gradients).total);
  }
}
BENCHMARK(BM_TrainingLoss)->Unit(benchmark::kMillisecond)->UseRealTime();

// A keyframe's RGB, depth (with holes), semantic colour and block-structured class ids.
void BM_PyramidRebuild(benchmark::State& state) {
  cv::Mat rgb(kHeight, kWidth, CV_8UC3);
  cv::Mat semantic_rgb(kHeight, kWidth, CV_8UC3);
  cv::Mat depth(kHeight, kWidth, CV_32FC1);
  cv::Mat ids(kHeight, kWidth, CV_16UC1);
  cv::randu(rgb, 0, 255);
  cv::randu(semantic_rgb, 0, 255);
  cv::randu(depth, -0.5, 4.0);  // about one pixel in nine without depth
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) ids.at<std::uint16_t>(v, u) = (u / 40 + v / 30) % 12;
  }
  const PinholeCamera camera(kWidth, kHeight, 525.0, 525.0, 319.5, 239.5);
  const ImagePyramidInput input{rgb, depth, semantic_rgb, ids};
  ImagePyramid pyramid = ImagePyramid::Build(camera, input);
  for (auto _ : state) {
    pyramid.Rebuild(camera, input);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PyramidRebuild)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AdamStep(benchmark::State& state) {
  GaussianModel model(0, 1'000'000);
  model.Append(static_cast<std::size_t>(state.range(0)));
  GaussianGradients gradients;
  gradients.ResetFor(model);
  for (float& value : gradients.position_x) value = 1e-3f;
  AdamOptimizer adam(AdamOptions{}, model);
  for (auto _ : state) adam.Step(&model, gradients);
  state.counters["gaussians"] = static_cast<double>(model.size());
}
BENCHMARK(BM_AdamStep)->Arg(500'000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace rgbds

BENCHMARK_MAIN();

// One full mapping iteration of GaussianMapper (render, tightly coupled loss, backward, Adam,
// densification statistics) on a keyframe of the synthetic sequence, per pyramid level, with the
// map seeded by the mapper itself at stride 2 (76,800 Gaussians at 640x480, the scale of the
// mapping issue's speed target: <= 0.17 s per iteration with 75k Gaussians).
//
//   build/bench/rgbds_mapper_benchmark --benchmark_repetitions=3

#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "rgbds/gaussian/gaussian_mapper.h"
#include "synthetic_frame.h"

namespace rgbds {
namespace {

// A mapper holding frame 0 of the synthetic sequence as keyframe 0, built once per seeding
// stride (seeding renders a synthetic frame: seconds).
GaussianMapper& Mapper(int stride, int threads) {
  static std::map<std::pair<int, int>, std::unique_ptr<GaussianMapper>> mappers;
  auto& mapper = mappers[{stride, threads}];
  if (mapper) return *mapper;
  const bench::SyntheticFrame synthetic = bench::LoadSyntheticFrame0("mapper_benchmark");
  const FrameData& frame = synthetic.frame;
  GaussianMapperOptions options;
  options.seeding.stride = stride;
  options.densify.interval = 0;  // a fixed Gaussian count
  options.threads = threads;
  mapper = std::make_unique<GaussianMapper>(synthetic.camera, options);
  mapper->AddKeyframe(
      0, *frame.T_world_cam,
      ImagePyramidInput{frame.rgb, frame.depth, frame.semantic_rgb, frame.semantic_ids});
  return *mapper;
}

// Args: {seeding stride, pyramid level, threads (0 = all)}.
void BM_MapperIteration(benchmark::State& state) {
  GaussianMapper& mapper =
      Mapper(static_cast<int>(state.range(0)), static_cast<int>(state.range(2)));
  const int level = static_cast<int>(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(mapper.StepOn(0, level).total);
  const GaussianMapperStats stats = mapper.stats();
  state.counters["gaussians"] = static_cast<double>(stats.gaussians);
  state.counters["width"] = mapper.camera().PyramidLevel(level).width();
}
BENCHMARK(BM_MapperIteration)
    ->ArgNames({"stride", "level", "threads"})
    ->Args({2, 0, 0})
    ->Args({2, 1, 0})
    ->Args({2, 2, 0})
    ->Args({2, 0, 1})
    ->Args({1, 0, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace rgbds

BENCHMARK_MAIN();

// One full mapping iteration of GaussianMapper (render, tightly coupled loss, backward, Adam,
// densification statistics), per pyramid level:
//
// * BM_MapperIteration: a keyframe of the synthetic sequence, with the map seeded by the mapper
//   itself at stride 2 (76,800 Gaussians at 640x480, all in view).
// * BM_RoomIteration: a room-sized map (every keyframe of a 24-frame loop of the synthetic
//   sequence seeded at stride 2, the demo's seeding), trained on its first keyframe, next to the
//   same iteration on a model that holds only the Gaussians visible from that keyframe (the ideal
//   a per-view iteration can reach). Both are timed in turn in every benchmark iteration; the
//   counters give the visible and total Gaussian counts, the ms of each and their ratio.
//
//   build/bench/rgbds_mapper_benchmark --benchmark_repetitions=3

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/io/dataset.h"
#include "rgbds/synth/synthetic_sequence.h"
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

// The room map and its visible-only twin, built once per thread count.
struct RoomMaps {
  std::unique_ptr<GaussianMapper> full;
  std::unique_ptr<GaussianMapper> visible_only;
  std::size_t total = 0, visible = 0;
};

ImagePyramidInput ImagesOf(const FrameData& frame) {
  return ImagePyramidInput{frame.rgb, frame.depth, frame.semantic_rgb, frame.semantic_ids};
}

RoomMaps& Room(int threads) {
  static std::map<int, RoomMaps> rooms;
  RoomMaps& room = rooms[threads];
  if (room.full) return room;
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() /
      ("rgbds_room_benchmark_" + std::to_string(static_cast<long>(::getpid())));
  SyntheticOptions synth;
  synth.frames = 24;  // one loop around the room, 15 degrees apart
  GenerateSyntheticSequence(folder, synth);
  const auto dataset = OpenDataset(folder);
  GaussianMapperOptions options;
  options.seeding.stride = 2;    // the demo's Gaussian.seedStride
  options.densify.interval = 0;  // a fixed Gaussian count
  options.threads = threads;
  room.full = std::make_unique<GaussianMapper>(dataset->camera(), options);
  FrameData first;
  for (std::size_t k = 0; k < dataset->size(); ++k) {
    const FrameData frame = dataset->Load(k);
    room.full->AddKeyframe(static_cast<std::uint32_t>(k), *frame.T_world_cam, ImagesOf(frame));
    if (k == 0) first = frame;
  }
  std::filesystem::remove_all(folder);

  // The Gaussians the rasterizer keeps for keyframe 0's view (in front, opaque enough, on
  // screen), as a model of their own.
  const GaussianModel& model = room.full->model();
  RasterizerOptions raster;
  raster.threads = threads;
  auto rasterizer = MakeCpuRasterizer(raster);
  const RenderView view{dataset->camera(), first.T_world_cam->inverse()};
  RenderOutput render;
  rasterizer->Forward(model, view, &render);
  GaussianGradients gradients;
  gradients.ResetFor(model);
  RenderOutputGradients output_gradients;
  output_gradients.alpha = render.alpha;  // d(alpha) = 1: every visible Gaussian gets a gradient
  for (float& value : output_gradients.alpha.data) value = 1.0f;
  rasterizer->Backward(model, view, render, output_gradients, &gradients);
  std::vector<bool> keep(model.size());
  for (std::size_t i = 0; i < model.size(); ++i) keep[i] = gradients.opacity_logit[i] != 0.0f;
  GaussianModel visible = model;
  visible.Compact(keep);
  room.total = model.size();
  room.visible = visible.size();
  room.visible_only = std::make_unique<GaussianMapper>(dataset->camera(), options);
  room.visible_only->RestoreKeyframe(room.full->KeyframeStates().front(), ImagesOf(first));
  room.visible_only->RestoreModel(visible);
  std::fprintf(stderr, "room map: %zu Gaussians over %zu keyframes, %zu visible from keyframe 0\n",
               room.total, dataset->size(), room.visible);
  return room;
}

double Milliseconds(std::chrono::steady_clock::duration duration) {
  return std::chrono::duration<double, std::milli>(duration).count();
}

// Args: {pyramid level, threads (0 = all)}.
void BM_RoomIteration(benchmark::State& state) {
  RoomMaps& room = Room(static_cast<int>(state.range(1)));
  const int level = static_cast<int>(state.range(0));
  double full_ms = 0.0, visible_ms = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(room.full->StepOn(0, level).total);
    const auto middle = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(room.visible_only->StepOn(0, level).total);
    const auto end = std::chrono::steady_clock::now();
    full_ms += Milliseconds(middle - start);
    visible_ms += Milliseconds(end - middle);
  }
  const double iterations = static_cast<double>(state.iterations());
  state.counters["total"] = static_cast<double>(room.total);
  state.counters["visible"] = static_cast<double>(room.visible);
  state.counters["full_ms"] = full_ms / iterations;
  state.counters["visible_only_ms"] = visible_ms / iterations;
  state.counters["ratio"] = full_ms / visible_ms;
  state.counters["width"] = room.full->camera().PyramidLevel(level).width();
}
BENCHMARK(BM_RoomIteration)
    ->ArgNames({"level", "threads"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace rgbds

BENCHMARK_MAIN();

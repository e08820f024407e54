// Figures of the CUDA back-end against the CPU one on the same scene (issue targets: forward +
// backward at 1200x680 with 300k Gaussians <= 3 ms on an H100, >= 50x the CPU back-end):
//   - kernels: forward + backward with the model resident (what a training iteration costs the
//     rasterizer; no host transfers), timed after a device synchronisation;
//   - interface: the Rasterizer interface on the CUDA back-end (uploads the model, downloads the
//     images and gradients on every call);
//   - cpu: the CPU back-end's forward + backward on the same scene;
//   - iteration: one full training iteration of GaussianMapper on the device (render, loss,
//     backward, statistics, Adam) on a 1200x680 keyframe of the same scene;
//   - mapping: GaussianMapper on the device at the default settings (a keyframe every 5 frames, 50
//     iterations per keyframe, 1000 final iterations, seeding stride 1, 3 pyramid levels) over a
//     150-frame path through the room: frames / mapping seconds, as `map` reports its frames/s.
// The scene is tests/support/rendered_room.h: Gaussians on the walls of a room (radius 1-3 cm),
// seen from inside.
// Prints one line per figure and, with --json FILE, writes them for tools/gpu_check.sh.
//
//   build/bench/rgbds_cuda_benchmark [--gaussians 300000] [--width 1200] [--height 680]
#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <vector>

#include "cuda/cuda_runtime.h"
#include "cuda/raster_kernels.h"
#include "cuda_buffers.h"
#include "rgbds/gaussian/compute_device.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/rasterizer.h"
// The room scene and its rendered keyframes are shared with the CUDA tests.
#include "../tests/support/rendered_room.h"

namespace rgbds {
namespace {

using Clock = std::chrono::steady_clock;

double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

RenderOutputGradients MakeOutputGradients(int width, int height) {
  RenderOutputGradients g;
  g.rgb = FloatImage(width, height, 3);
  g.depth = FloatImage(width, height, 1);
  g.semantic = FloatImage(width, height, 3);
  std::size_t k = 0;
  for (FloatImage* image : {&g.rgb, &g.depth, &g.semantic}) {
    for (float& w : image->data) {
      w = static_cast<float>((k++ * 2654435761u) % 2001) / 1000.0f - 1.0f;
    }
  }
  return g;
}

struct Timing {
  double median_ms = 0.0;
  double min_ms = 0.0;
};

template <typename Function>
Timing Time(int repeats, Function&& function) {
  function();  // warm-up: sizes every buffer
  std::vector<double> samples;
  for (int r = 0; r < repeats; ++r) {
    const Clock::time_point start = Clock::now();
    function();
    samples.push_back(MillisecondsSince(start));
  }
  std::sort(samples.begin(), samples.end());
  return {samples[samples.size() / 2], samples.front()};
}

int Main(int argc, char** argv) {
  CLI::App app{"CUDA back-end benchmark: rasterizer forward + backward against the CPU"};
  std::size_t gaussians = 300000;
  int width = 1200, height = 680, repeats = 50, cpu_repeats = 3, mapping_frames = 150;
  std::string json_path;
  app.add_option("--gaussians", gaussians, "Gaussians in the scene")->capture_default_str();
  app.add_option("--width", width, "Image width")->capture_default_str();
  app.add_option("--height", height, "Image height")->capture_default_str();
  app.add_option("--repeats", repeats, "Timed CUDA repetitions")->capture_default_str();
  app.add_option("--cpu-repeats", cpu_repeats, "Timed CPU repetitions (0: skip the CPU)")
      ->capture_default_str();
  app.add_option("--mapping-frames", mapping_frames,
                 "Frames of the mapping measurement (0: skip it)")
      ->capture_default_str();
  app.add_option("--json", json_path, "Write the figures to this JSON file");
  CLI11_PARSE(app, argc, argv);
  if (CudaDeviceCount() == 0) {
    fmt::print(stderr, "cuda_benchmark: {}\n", CudaUnavailableReason());
    return 2;
  }
  const PinholeCamera camera(width, height, 0.8 * width, 0.8 * width, 0.5 * width - 0.5,
                             0.5 * height - 0.5);
  const GaussianModel model = test::MakeRoomModel(gaussians, 1);
  const RenderView view{camera, test::RoomPose(0).inverse()};
  const RasterizerOptions options;
  nlohmann::json figures = {{"device", CudaDeviceDescription()},
                            {"gaussians", gaussians},
                            {"width", width},
                            {"height", height}};
  fmt::print("device: {}\nscene: {} Gaussians at {}x{}\n", CudaDeviceDescription(), gaussians,
             width, height);

  // Kernels with the model resident.
  CudaModelBuffers device_model;
  device_model.Upload(model);
  CudaRenderBuffers images;
  images.Resize(width, height);
  CudaGradientBuffers device_gradients;
  const RenderOutputGradients output_gradients = MakeOutputGradients(width, height);
  cuda::DeviceArray<float> grad_rgb, grad_depth, grad_semantic;
  grad_rgb.Upload(output_gradients.rgb.data);
  grad_depth.Upload(output_gradients.depth.data);
  grad_semantic.Upload(output_gradients.semantic.data);
  cuda::OutputGradientsView planes;
  planes.rgb = grad_rgb.data();
  planes.depth = grad_depth.data();
  planes.semantic = grad_semantic.data();
  cuda::RasterizerState state;
  const cuda::RasterView raster_view = MakeRasterView(view, options);
  const Timing forward = Time(repeats, [&] {
    state.Forward(device_model.view(), raster_view, images.targets());
    cuda::Synchronize("forward");
  });
  const Timing forward_backward = Time(repeats, [&] {
    state.Forward(device_model.view(), raster_view, images.targets());
    device_gradients.ResizeAndZero(device_model.count(), device_model.sh_degree());
    state.Backward(device_model.view(), raster_view, planes, device_gradients.view());
    cuda::Synchronize("forward + backward");
  });
  fmt::print(
      "kernels: forward {:.3f} ms, forward + backward {:.3f} ms (median of {}; min {:.3f}); "
      "{} visible, {} tile pairs\n",
      forward.median_ms, forward_backward.median_ms, repeats, forward_backward.min_ms,
      state.counts().visible, state.counts().pairs);
  figures["kernels_forward_ms"] = forward.median_ms;
  figures["kernels_forward_backward_ms"] = forward_backward.median_ms;
  figures["tile_pairs"] = state.counts().pairs;

  // The Rasterizer interface (host transfers included).
  std::unique_ptr<Rasterizer> cuda_rasterizer = MakeCudaRasterizer(options);
  RenderOutput output;
  GaussianGradients gradients;
  const Timing interface = Time(std::max(3, repeats / 5), [&] {
    cuda_rasterizer->Forward(model, view, &output);
    gradients.ResetFor(model);
    cuda_rasterizer->Backward(model, view, output, output_gradients, &gradients);
  });
  fmt::print("interface (with uploads and downloads): forward + backward {:.3f} ms\n",
             interface.median_ms);
  figures["interface_forward_backward_ms"] = interface.median_ms;

  if (cpu_repeats > 0) {
    std::unique_ptr<Rasterizer> cpu = MakeCpuRasterizer(options);
    const Timing cpu_time = Time(cpu_repeats, [&] {
      cpu->Forward(model, view, &output);
      gradients.ResetFor(model);
      cpu->Backward(model, view, output, output_gradients, &gradients);
    });
    const double ratio = cpu_time.median_ms / forward_backward.median_ms;
    fmt::print("cpu ({} threads): forward + backward {:.1f} ms; CUDA kernels are {:.1f}x faster\n",
               cpu->stats().threads, cpu_time.median_ms, ratio);
    figures["cpu_forward_backward_ms"] = cpu_time.median_ms;
    figures["cpu_threads"] = cpu->stats().threads;
    figures["speedup_vs_cpu"] = ratio;
  }

  // A full training iteration on the device, on a keyframe rendered from the scene itself.
  {
    const test::RenderedFrame frame =
        test::RenderRoom(model, camera, test::RoomPose(0), *cuda_rasterizer);
    GaussianMapperOptions mapper_options;
    mapper_options.device = ComputeDevice::kCuda;
    mapper_options.densify.interval = 0;
    mapper_options.densify.max_gaussians = std::max<std::size_t>(gaussians, 1);
    GaussianMapper mapper(camera, mapper_options);
    mapper.AddKeyframe(0, frame.T_world_cam, frame.images);
    mapper.RestoreModel(model);  // the benchmark's scene, not the seeds
    const Timing iteration = Time(repeats, [&] { mapper.StepOn(0, 0); });
    fmt::print(
        "training iteration on the device (render, loss, backward, Adam) at {}x{}: "
        "{:.3f} ms ({:.0f} it/s)\n",
        width, height, iteration.median_ms, 1000.0 / iteration.median_ms);
    figures["iteration_ms"] = iteration.median_ms;
  }

  // Mapping a sequence at the default settings.
  if (mapping_frames > 0) {
    const GaussianOptions defaults;
    GaussianMapperOptions mapper_options = GaussianMapperOptions::FromSettings(defaults);
    mapper_options.device = ComputeDevice::kCuda;
    GaussianMapper mapper(camera, mapper_options);
    const Clock::time_point start = Clock::now();
    for (int k = 0; k < mapping_frames; k += defaults.keyframe_every) {
      const test::RenderedFrame frame =
          test::RenderRoom(model, camera, test::RoomPose(k), *cuda_rasterizer);
      mapper.AddKeyframe(static_cast<std::uint32_t>(k), frame.T_world_cam, frame.images);
      mapper.Train(defaults.iterations_per_keyframe);
    }
    mapper.Train(defaults.final_iterations);
    const GaussianMapperStats stats = mapper.stats();
    const double seconds = stats.training_seconds;
    fmt::print(
        "mapping {} frames at {}x{} (default settings): {} keyframes, {} iterations, {} "
        "Gaussians, {:.2f} s of mapping ({:.1f} s wall with the keyframes' rendering): "
        "{:.1f} frames/s, {:.0f} it/s\n",
        mapping_frames, width, height, stats.keyframes, stats.iterations, stats.gaussians, seconds,
        MillisecondsSince(start) / 1000.0, mapping_frames / seconds,
        static_cast<double>(stats.iterations) / seconds);
    figures["mapping_frames_per_second"] = mapping_frames / seconds;
    figures["mapping_iterations_per_second"] = static_cast<double>(stats.iterations) / seconds;
    figures["mapping_gaussians"] = stats.gaussians;
  }

  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << figures.dump(2) << "\n";
  }
  return 0;
}

}  // namespace
}  // namespace rgbds

int main(int argc, char** argv) {
  try {
    return rgbds::Main(argc, argv);
  } catch (const std::exception& error) {
    fmt::print(stderr, "cuda_benchmark: error: {}\n", error.what());
    return 1;
  }
}

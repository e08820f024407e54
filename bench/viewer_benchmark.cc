// The browser viewer on a large map: frame and sort times in headless Chromium.
//
//   rgbds_viewer_benchmark [--gaussians N] [--frames F] [--width W --height H] [--json]
//
// Writes a run folder with N random Gaussians on the walls of a 6 x 4 x 3 m room (no dataset),
// converts and serves it as `rgbds_slam view` does, opens it in headless Chromium and has the page
// orbit the camera for F frames (rgbdsViewer.benchmark): each frame moves the view, so the sort
// worker re-sorts continually, as during interactive navigation. Prints the conversion time, the
// time until the page had drawn the map, the frame times (mean, median, p95) and the worker's sort
// times. Chromium here renders WebGL with SwiftShader, a CPU rasterizer: frame times are those of
// a machine without a GPU, an upper bound for a browser with one. The sort times are the worker's
// own (JavaScript on a CPU core) and carry over.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include <fmt/format.h>
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "headless_chromium.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/viewer/viewer_server.h"
#include "rgbds/viewer/viewer_site.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// N Gaussians spread over the six faces of the room (as a mapped room's are), 1-3 cm radius.
rgbds::GaussianModel RoomModel(std::size_t count) {
  rgbds::GaussianModel model(0, count);
  model.Reserve(count);
  model.Append(count);
  std::mt19937 random(7);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const float size[3] = {6.0f, 4.0f, 3.0f};
  for (std::size_t i = 0; i < count; ++i) {
    float p[3] = {unit(random) * size[0] - 3.0f, unit(random) * size[1] - 2.0f,
                  unit(random) * size[2] - 1.5f};
    const int axis = static_cast<int>(i % 3);
    p[axis] = (unit(random) < 0.5f ? -0.5f : 0.5f) * size[axis];
    model.position_x[i] = p[0];
    model.position_y[i] = p[1];
    model.position_z[i] = p[2];
    model.log_radius[i] = std::log(0.01f + 0.02f * unit(random));
    model.opacity_logit[i] = 2.0f;
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = unit(random) * 3.0f - 1.5f;
      model.semantic[3 * i + c] = static_cast<float>((i / 1000 + c) % 7) / 6.0f;
    }
  }
  return model;
}

// Eight poses on a circle in the room, looking outwards (OpenCV axes: z forward, y down; world
// z up).
rgbds::Trajectory RoomTrajectory() {
  rgbds::Trajectory trajectory;
  for (int k = 0; k < 8; ++k) {
    const double angle = 2.0 * M_PI * k / 8.0;
    const Eigen::Vector3d forward(std::cos(angle), std::sin(angle), 0.0);
    const Eigen::Vector3d down(0.0, 0.0, -1.0);
    Eigen::Matrix3d rotation;
    rotation.col(2) = forward;
    rotation.col(1) = down;
    rotation.col(0) = down.cross(forward);
    trajectory.push_back(
        {k / 30.0,
         rgbds::MakePose(rotation, Eigen::Vector3d(0.5 * forward.x(), 0.5 * forward.y(), 0))});
  }
  return trajectory;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("The browser viewer's frame and sort times on a large map (headless Chromium)");
  std::size_t gaussians = 1'000'000;
  int frames = 60, width = 1280, height = 800;
  bool json_output = false;
  app.add_option("--gaussians", gaussians, "Gaussians in the map")->capture_default_str();
  app.add_option("--frames", frames, "Frames of camera motion measured")->capture_default_str();
  app.add_option("--width", width, "Viewport width")->capture_default_str();
  app.add_option("--height", height, "Viewport height")->capture_default_str();
  app.add_flag("--json", json_output, "Print the figures as one JSON object");
  CLI11_PARSE(app, argc, argv);

  rgbds::testing::ChromiumOptions browser_options;
  browser_options.width = width;
  browser_options.height = height;
  browser_options.timeout_seconds = 600.0;
  std::string why;
  if (!rgbds::testing::HeadlessChromium::Available(browser_options, &why)) {
    std::fprintf(stderr, "rgbds_viewer_benchmark: %s\n", why.c_str());
    return 1;
  }

  const fs::path run_dir =
      fs::temp_directory_path() / fmt::format("rgbds_viewer_benchmark_{}", ::getpid());
  fs::create_directories(run_dir);
  rgbds::WriteGaussianPly(run_dir / "gaussians.ply", RoomModel(gaussians));
  const rgbds::Trajectory trajectory = RoomTrajectory();
  rgbds::WriteTumTrajectory(run_dir / "trajectory.txt", trajectory);
  rgbds::WriteTumTrajectory(run_dir / "keyframes.txt", trajectory);

  nlohmann::json figures = {{"gaussians", gaussians}, {"viewport", {width, height}}};
  int status = 0;
  try {
    auto start = Clock::now();
    const rgbds::viewer::ViewerSite site = rgbds::viewer::ViewerSite::Build(run_dir);
    figures["site_build_s"] = Seconds(start);
    rgbds::viewer::ViewerServerOptions server_options;
    server_options.port = 0;
    rgbds::viewer::ViewerServer server(server_options);
    server.Start(site);

    rgbds::testing::HeadlessChromium browser(browser_options);
    figures["renderer"] = browser.Evaluate(
        "(() => { const gl = document.createElement('canvas').getContext('webgl2');"
        " const info = gl.getExtension('WEBGL_debug_renderer_info');"
        " return info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : 'unknown'; })()");
    start = Clock::now();
    browser.Navigate(server.url());
    browser.Evaluate("window.rgbdsViewer.ready.then(() => true)");
    figures["load_to_first_frame_s"] = Seconds(start);
    figures["page"] =
        browser.Evaluate(fmt::format("window.rgbdsViewer.benchmark({{frames: {}}})", frames));
    for (const auto& message : browser.Errors()) {
      std::fprintf(stderr, "console error: %s\n", message.text.c_str());
      status = 1;
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rgbds_viewer_benchmark: %s\n", error.what());
    status = 1;
  }
  std::error_code ignored;
  fs::remove_all(run_dir, ignored);
  if (status != 0) return status;

  if (json_output) {
    std::printf("%s\n", figures.dump(1).c_str());
    return 0;
  }
  const nlohmann::json& page = figures["page"];
  std::printf("viewer benchmark: %zu Gaussians, %dx%d viewport, WebGL renderer: %s\n", gaussians,
              width, height, figures["renderer"].get<std::string>().c_str());
  std::printf("  site build (PLY -> .splat, scene.json)   %8.2f s\n",
              figures["site_build_s"].get<double>());
  std::printf("  page load to first drawn frame           %8.2f s\n",
              figures["load_to_first_frame_s"].get<double>());
  std::printf(
      "  frame time over %3d moving frames        mean %.1f ms, median %.1f ms, p95 %.1f ms "
      "(%.1f frames/s)\n",
      page["frames"].get<int>(), page["frame_ms_mean"].get<double>(),
      page["frame_ms_median"].get<double>(), page["frame_ms_p95"].get<double>(),
      1000.0 / page["frame_ms_mean"].get<double>());
  std::printf(
      "  worker sort of the map                   mean %.1f ms, median %.1f ms over %d "
      "sorts\n",
      page["sort_ms_mean"].get<double>(), page["sort_ms_median"].get<double>(),
      page["sorts"].get<int>());
  return 0;
}

#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.h"
#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/gaussian/gaussian_map_io.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/gaussian/rasterizer.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/slam/map_folder.h"

namespace rgbds::app {
namespace {

struct RenderArguments {
  std::string map_path;
  std::string poses_path;
  std::string config_path;
  std::string out_dir;
  int pyramid_level = 0;
  int every = 1;
  int threads = 0;
  bool depth_exr = false;
};

// --map is a 3DGS PLY file, a map database folder (a run's map/: its gaussians.bin, after the
// folder's checksums are verified), or a run folder (its gaussians.ply, else its map/).
GaussianModel ReadMap(const std::filesystem::path& map, std::string* source) {
  auto from_database = [source](const std::filesystem::path& folder) {
    const slam::MapManifest manifest = slam::ReadMapFolder(folder);
    RGBDS_CHECK(manifest.Find(kGaussianMapFile) != nullptr,
                "map folder {} holds no Gaussian map ({}), expected a map saved by `run` with "
                "Gaussian mapping",
                folder.string(), kGaussianMapFile);
    *source = (folder / kGaussianMapFile).string();
    return ReadGaussianMapModel(folder / kGaussianMapFile);
  };
  if (!std::filesystem::is_directory(map)) {
    *source = map.string();
    return ReadGaussianPly(map);
  }
  if (std::filesystem::exists(map / "manifest.json")) return from_database(map);
  if (std::filesystem::exists(map / "gaussians.ply")) {
    *source = (map / "gaussians.ply").string();
    return ReadGaussianPly(map / "gaussians.ply");
  }
  RGBDS_CHECK(std::filesystem::exists(map / "map" / "manifest.json"),
              "map folder {} holds no gaussians.ply, manifest.json or map/ (expected a 3DGS PLY "
              "file, a map database folder or a run folder)",
              map.string());
  return from_database(map / "map");
}

PinholeCamera RenderCamera(const Settings& settings, int pyramid_level) {
  RGBDS_CHECK(settings.has_camera,
              "{}: render needs a settings file with camera intrinsics (Camera1.fx/fy/cx/cy, "
              "Camera.width/height)",
              settings.source.string());
  const PinholeCamera camera = settings.camera.EffectiveCamera();
  return pyramid_level == 0 ? camera : camera.PyramidLevel(pyramid_level);
}

int RunRender(const RenderArguments& arguments) {
  // Everything is read and checked before the output folder is created, so that a bad argument
  // leaves nothing behind.
  const Settings settings = LoadSettings(arguments.config_path);
  RenderView view;
  view.camera = RenderCamera(settings, arguments.pyramid_level);
  const Trajectory trajectory = ReadTumTrajectory(arguments.poses_path);
  RGBDS_CHECK(!trajectory.empty(), "trajectory {} holds no poses, expected at least one",
              arguments.poses_path);
  std::string map_file;
  const GaussianModel model = ReadMap(arguments.map_path, &map_file);

  const std::filesystem::path out_dir = arguments.out_dir;
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  RGBDS_CHECK(!error && std::filesystem::is_directory(out_dir),
              "cannot create output folder {} ({})", out_dir.string(),
              error ? error.message() : "a file of that name exists");

  RasterizerOptions rasterizer_options;
  rasterizer_options.threads = arguments.threads;
  const std::unique_ptr<Rasterizer> rasterizer = MakeCpuRasterizer(rasterizer_options);
  RenderOutput output;
  const std::size_t every = static_cast<std::size_t>(arguments.every);
  const std::size_t frames = (trajectory.size() + every - 1) / every;
  ProgressMeter progress("render", frames);
  std::size_t rendered = 0;
  for (std::size_t pose_index = 0; pose_index < trajectory.size(); pose_index += every) {
    view.T_cam_world = trajectory[pose_index].T_world_cam.inverse();
    rasterizer->Forward(model, view, &output);
    WriteRenderedFrame(out_dir, pose_index, output, settings.rgbd.depth_map_factor,
                       RenderedFiles{arguments.depth_exr, /*semantic=*/true});
    ++rendered;
    progress.Update(rendered);
  }
  fmt::print("render: wrote {} frame{} of {}x{} ({} Gaussians from {}) to {}\n", rendered,
             rendered == 1 ? "" : "s", view.camera.width(), view.camera.height(), model.size(),
             map_file, out_dir.string());
  return 0;
}

}  // namespace

Action RegisterRenderCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "render",
      "Render a Gaussian map at the poses of a trajectory: rgb_N.png, depth_N.png (16-bit, "
      "RGBD.DepthMapFactor per metre), with --depth-exr depth_N.exr (float metres), and "
      "semantic_N.png, N the pose "
      "index. Depth is the alpha-normalised expected depth where the accumulated alpha exceeds "
      "0.5, else 0");
  auto arguments = std::make_shared<RenderArguments>();
  command
      ->add_option("--map", arguments->map_path,
                   "3DGS PLY map, a map database folder (a run's map/) or a run folder")
      ->required();
  command
      ->add_option("--poses", arguments->poses_path,
                   "TUM trajectory (timestamp tx ty tz qx qy qz qw, camera-to-world)")
      ->required();
  command->add_option("--config", arguments->config_path, "Settings file with the camera")
      ->required();
  command
      ->add_option("--out", arguments->out_dir,
                   "Output folder (created if missing; files of the same names are replaced)")
      ->required();
  command
      ->add_option("--level", arguments->pyramid_level,
                   "Pyramid level: 0 = the settings' camera, each level halves the image")
      ->check(CLI::Range(0, 10))
      ->capture_default_str();
  command->add_option("--every", arguments->every, "Render every N-th pose")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()))
      ->capture_default_str();
  command->add_flag("--depth-exr", arguments->depth_exr,
                    "Also write each depth as float32 metres (depth_N.exr)");
  command->add_option("--threads", arguments->threads, "Rasterizer threads (0 = all cores)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  return [arguments]() { return RunRender(*arguments); };
}

}  // namespace rgbds::app

#include "rgbds/synth/synthetic_sequence.h"

#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>

#include "camera_path.h"
#include "renderer.h"
#include "rgbds/core/error.h"
#include "rgbds/io/trajectory_io.h"
#include "scene.h"
#include "sensor_noise.h"
#include "sequence_writer.h"

namespace rgbds {

namespace {
// Larger images are almost certainly a typo, and would need gigabytes per frame.
constexpr int kMaxImageSide = 16384;
}  // namespace

void SyntheticOptions::Check() const {
  RGBDS_CHECK(frames > 0, "--frames {}: expected a positive frame count", frames);
  RGBDS_CHECK(width > 0, "--width {}: expected a positive image width", width);
  RGBDS_CHECK(height > 0, "--height {}: expected a positive image height", height);
  RGBDS_CHECK(width <= kMaxImageSide, "--width {}: expected at most {} pixels", width,
              kMaxImageSide);
  RGBDS_CHECK(height <= kMaxImageSide, "--height {}: expected at most {} pixels", height,
              kMaxImageSide);
  // ORB-SLAM3 stores Camera.fps as an integer: below 1 it would read 0.
  RGBDS_CHECK(std::isfinite(fps) && fps >= 1.0, "--fps {}: expected a frame rate of at least 1",
              fps);
  RGBDS_CHECK(std::isfinite(fx) && fx >= 0.0 && std::isfinite(fy) && fy >= 0.0,
              "--fx {} / --fy {}: expected a positive focal length in pixels (0 = width / 2)", fx,
              fy);
  RGBDS_CHECK(std::isfinite(cx) && cx >= 0.0 && cx < width,
              "--cx {}: expected a principal point inside the {}-pixel-wide image (0 = centre)", cx,
              width);
  RGBDS_CHECK(std::isfinite(cy) && cy >= 0.0 && cy < height,
              "--cy {}: expected a principal point inside the {}-pixel-high image (0 = centre)", cy,
              height);
  RGBDS_CHECK(textures == "blocky" || textures == "smooth" || textures == "soft",
              "--textures '{}': expected blocky, smooth or soft", textures);
  RGBDS_CHECK(threads >= 0, "--threads {}: expected 0 (all cores) or a positive thread count",
              threads);
}

PinholeCamera SyntheticCamera(const SyntheticOptions& options) {
  options.Check();
  const double focal = 0.5 * options.width;  // 90-degree horizontal field of view
  auto or_default = [](double value, double fallback) { return value > 0.0 ? value : fallback; };
  return PinholeCamera(options.width, options.height, or_default(options.fx, focal),
                       or_default(options.fy, or_default(options.fx, focal)),
                       or_default(options.cx, 0.5 * (options.width - 1)),
                       or_default(options.cy, 0.5 * (options.height - 1)));
}

std::vector<Pose> SyntheticTrajectory(const SyntheticOptions& options) {
  options.Check();
  std::vector<Pose> poses;
  poses.reserve(static_cast<std::size_t>(options.frames));
  for (int i = 0; i < options.frames; ++i) {
    poses.push_back(synth::CameraPathPose(static_cast<double>(i) / options.frames));
  }
  return poses;
}

SemanticPalette SyntheticPalette() {
  SemanticPalette palette = SemanticPalette::Default(synth::kNumClasses);
  for (const synth::ClassInfo& info : synth::SemanticClasses()) {
    palette.Set(info.id, info.rgb, info.name);
  }
  return palette;
}

SyntheticStats GenerateSyntheticSequence(const std::filesystem::path& out_dir,
                                         const SyntheticOptions& options,
                                         const std::function<void(int, int)>& progress) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  synth::PrepareOutputFolder(out_dir);
  if (std::lround(options.fps) != options.fps) {
    spdlog::warn(
        "synth: settings.yaml holds Camera.fps {} (an integer, as ORB-SLAM3 reads it); "
        "timestamps use {}",
        std::lround(options.fps), options.fps);
  }

  const PinholeCamera camera = SyntheticCamera(options);
  const std::vector<Pose> poses = SyntheticTrajectory(options);
  // settings.yaml first: it marks the folder as ours, should the run be interrupted.
  synth::WriteTextFile(out_dir / "settings.yaml", synth::SettingsYamlText(options, camera));

  synth::Scene scene = synth::BuildScene(options.seed);
  scene.smooth_textures = options.textures != "blocky";
  scene.soft_textures = options.textures == "soft";
  synth::SceneRenderer renderer(scene, camera);
  synth::RenderedFrame frame;
  spdlog::info("synth: rendering {} frames of {}x{} (seed {}, noise {}) into {}", options.frames,
               options.width, options.height, options.seed, options.noise ? "on" : "off",
               out_dir.string());
  for (int i = 0; i < options.frames; ++i) {
    renderer.Render(poses[i], options.threads, &frame);
    if (options.noise) synth::ApplySensorNoise(options.seed, i, options.threads, &frame);
    synth::WriteFrameImages(out_dir, i, frame.rgb, frame.depth, frame.class_ids);
    if (progress) progress(i + 1, options.frames);
  }

  Trajectory ground_truth;
  ground_truth.reserve(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ground_truth.push_back({static_cast<double>(i) / options.fps, poses[i]});
  }
  synth::WriteTextFile(out_dir / "traj_w_c.txt", synth::MatrixTrajectoryText(poses));
  WriteTumTrajectory(out_dir / "groundtruth.txt", ground_truth);
  SyntheticPalette().Save(out_dir / "semantic_palette.txt");

  SyntheticStats stats;
  stats.frames = options.frames;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stats.frames_per_second = stats.seconds > 0.0 ? stats.frames / stats.seconds : 0.0;
  spdlog::debug("synth: wrote {} frames in {:.2f} s ({:.2f} frames/s)", stats.frames, stats.seconds,
                stats.frames_per_second);
  return stats;
}

}  // namespace rgbds

#pragma once

// A small run folder for the viewer tests: a 6-frame synthetic dataset and, beside it, what
// `rgbds_slam run` would write (a few Gaussians, the ground truth as the trajectory, keyframes at
// frames 0 and 3, three sparse points, map/source.json naming the dataset).

#include <filesystem>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "io_test_support.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds::viewer {

using test::TempDir;

struct SmallRun {
  std::filesystem::path dataset_dir;
  std::filesystem::path run_dir;
  GaussianModel model;
  std::vector<Pose> poses;  // ground truth of every frame
};

inline SmallRun MakeSmallRun(const std::filesystem::path& root) {
  SmallRun run;
  run.dataset_dir = root / "dataset";
  run.run_dir = root / "run";
  SyntheticOptions options;
  options.frames = 6;
  options.width = 64;
  options.height = 48;
  options.threads = 1;
  GenerateSyntheticSequence(run.dataset_dir, options);
  run.poses = SyntheticTrajectory(options);
  std::filesystem::create_directories(run.run_dir / "map");

  // Four Gaussians in the floor and wall classes' colours (2 each).
  const SemanticPalette palette = SyntheticPalette();
  run.model = GaussianModel(0, 16);
  run.model.Append(4);
  const int classes[4] = {1, 2, 2, 1};
  for (std::size_t i = 0; i < 4; ++i) {
    run.model.position_x[i] = 0.1f * static_cast<float>(i);
    run.model.position_y[i] = 0.2f;
    run.model.position_z[i] = 1.5f;
    run.model.log_radius[i] = -3.0f;
    run.model.opacity_logit[i] = 1.0f;
    const auto rgb = palette.Color(classes[i]);
    for (int c = 0; c < 3; ++c) {
      run.model.sh_dc[3 * i + c] = 0.1f * static_cast<float>(c);
      run.model.semantic[3 * i + c] = static_cast<float>(rgb[c]) / 255.0f;
    }
  }
  WriteGaussianPly(run.run_dir / "gaussians.ply", run.model);

  Trajectory trajectory;
  for (std::size_t i = 0; i < run.poses.size(); ++i) {
    trajectory.push_back({static_cast<double>(i) / options.fps, run.poses[i]});
  }
  WriteTumTrajectory(run.run_dir / "trajectory.txt", trajectory);
  WriteTumTrajectory(run.run_dir / "keyframes.txt", {trajectory[0], trajectory[3]});

  std::ofstream points(run.run_dir / "points.ply", std::ios::binary);
  points << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
         << "property float y\nproperty float z\nproperty uchar observations\nend_header\n";
  for (int k = 0; k < 3; ++k) {
    const float xyz[3] = {static_cast<float>(k), 2.5f, -1.0f};
    const unsigned char observations = 2;
    points.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
    points.write(reinterpret_cast<const char*>(&observations), 1);
  }
  points.close();
  std::ofstream(run.run_dir / "map" / "source.json")
      << "{\"dataset\": \"" << run.dataset_dir.string()
      << "\", \"layout\": \"replica-semantic-nerf\"}\n";
  return run;
}

}  // namespace rgbds::viewer

#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/io/semantic_palette.h"

namespace rgbds {

// `rgbds_slam synth`: the project's own RGB-D + semantic sequence, rendered on the CPU.
struct SyntheticOptions {
  // Number of frames: one loop around the room. At 300 (10 s at 30 fps) the camera moves at most
  // 3.3 cm and 1.9 degrees per frame, like a handheld sensor; fewer frames sample the same loop
  // more coarsely.
  int frames = 300;
  int width = 640;  // image size; intrinsics follow the Semantic-NeRF 90-degree convention
  int height = 480;
  // Intrinsics in pixels; 0 = the convention (fx = fy = width / 2, the principal point at the
  // image centre), so that scenes with other lenses can be rendered (issue 24: a tracker tuned on
  // one focal length only).
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  // Texture style: "blocky" (the default: sharp-edged patterns over noise, corners at many
  // scales), "smooth" (fractal noise only, under the same point lights) or "soft" (coarser
  // noise of lower contrast: few texture corners, most corners are silhouettes).
  std::string textures = "blocky";
  std::uint64_t seed = 1;  // scene texture / object placement / noise seed
  bool noise = false;      // Kinect-like depth noise, missing-depth holes, image noise
  double fps = 30.0;       // written to the settings file (timestamps = index / fps)
  int threads = 0;  // rendering threads (0 = OpenMP's default); the output does not depend on it

  // Throws rgbds::Error for non-positive sizes or frame counts, sizes over 16384, fps < 1 or
  // a negative thread count.
  void Check() const;
};

struct SyntheticStats {
  int frames = 0;
  double seconds = 0.0;  // wall time of rendering and writing
  double frames_per_second = 0.0;
};

// Renders the sequence into `out_dir` in the Semantic-NeRF Replica layout (rgb/rgb_N.png,
// depth/depth_N.png in millimetres, semantic_class/semantic_class_N.png, traj_w_c.txt), plus
// semantic_palette.txt, groundtruth.txt (TUM format) and settings.yaml for the ordinary reader.
// `progress(done, total)` is called after each frame when given.
//
// `out_dir` may be new, empty, or an earlier output of this function (which is then replaced);
// any other existing content is an rgbds::Error, so that no unrelated folder is overwritten.
SyntheticStats GenerateSyntheticSequence(const std::filesystem::path& out_dir,
                                         const SyntheticOptions& options,
                                         const std::function<void(int, int)>& progress = {});

// The camera of the sequence: the options' intrinsics, each 0 one by the convention fx = fy =
// width / 2, cx = (width - 1) / 2, cy = (height - 1) / 2.
PinholeCamera SyntheticCamera(const SyntheticOptions& options);

// T_world_cam of every frame (OpenCV camera axes, world z up); frame i lies at phase i / frames
// of a closed loop, so the last pose is one step before the first. It does not depend on the seed.
std::vector<Pose> SyntheticTrajectory(const SyntheticOptions& options);

// Names and colours of the sequence's semantic classes (0 = void, 1 floor, 2 wall, 3 ceiling,
// 4 table, 5 box, 6 ball, 7 vase, 8 chair, 9 painting, 10 rug).
SemanticPalette SyntheticPalette();

}  // namespace rgbds

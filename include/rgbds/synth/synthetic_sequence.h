#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>

namespace rgbds {

// `rgbds_slam synth`: the project's own RGB-D + semantic sequence, rendered on the CPU.
struct SyntheticOptions {
  int frames = 300;  // number of frames
  int width = 640;   // image size; intrinsics follow the Semantic-NeRF 90-degree convention
  int height = 480;
  std::uint64_t seed = 1;  // scene texture / object placement / noise seed
  bool noise = false;      // Kinect-like depth noise, missing-depth holes, image noise
  double fps = 30.0;       // written to the settings file (timestamps = index / fps)

  void Check() const;  // throws rgbds::Error for non-positive sizes or frame counts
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
SyntheticStats GenerateSyntheticSequence(const std::filesystem::path& out_dir,
                                         const SyntheticOptions& options,
                                         const std::function<void(int, int)>& progress = {});

}  // namespace rgbds

#pragma once

// Frame 0 of the default synthetic sequence (640x480), for benchmarks that need a realistic
// keyframe: rendered into a temporary folder, read back with the ordinary reader, folder removed.

#include <unistd.h>

#include <filesystem>
#include <string>

#include "rgbds/io/dataset.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds::bench {

struct SyntheticFrame {
  PinholeCamera camera;
  FrameData frame;  // with its ground-truth T_world_cam
};

inline SyntheticFrame LoadSyntheticFrame0(const std::string& tag) {
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() /
      ("rgbds_" + tag + "_" + std::to_string(static_cast<long>(::getpid())));
  SyntheticOptions synth;
  synth.frames = 1;
  GenerateSyntheticSequence(folder, synth);
  const auto dataset = OpenDataset(folder);
  SyntheticFrame result{dataset->camera(), dataset->Load(0)};
  std::filesystem::remove_all(folder);
  return result;
}

}  // namespace rgbds::bench

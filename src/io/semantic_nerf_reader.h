#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// Replica as released by Semantic-NeRF, and what `rgbds_slam synth` writes: rgb/rgb_N.png,
// depth/depth_N.png (millimetres), optional semantic_class/semantic_class_N.png, traj_w_c.txt,
// optional semantic_palette.txt. N is not zero-padded.
bool LooksLikeSemanticNerf(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenSemanticNerf(const std::filesystem::path& root,
                                          const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

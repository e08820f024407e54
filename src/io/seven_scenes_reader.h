#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// Microsoft 7-Scenes, one sequence folder: frame-XXXXXX.color.png|jpg, frame-XXXXXX.depth.png
// (millimetres; 0 and 65535 invalid), frame-XXXXXX.pose.txt (4x4 camera-to-world). No timestamps:
// frame number / fps.
bool LooksLikeSevenScenes(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenSevenScenes(const std::filesystem::path& root,
                                         const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

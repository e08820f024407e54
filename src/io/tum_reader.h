#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// TUM RGB-D: rgb.txt, depth.txt (`timestamp path`), optional groundtruth.txt (TUM poses), or an
// association file `t_rgb rgb/x.png t_depth depth/x.png` (Dataset.associationFile, or
// associations.txt when present). Depth is value / 5000 m. Each frame's ground truth is the
// groundtruth.txt pose nearest its rgb timestamp (within Dataset.maxTimeDifference);
// ReferenceTrajectory() is every pose of groundtruth.txt.
bool LooksLikeTum(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenTum(const std::filesystem::path& root,
                                 const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

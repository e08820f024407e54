#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// Replica as released by NICE-SLAM: <scene>/results/frame%06d.jpg, results/depth%06d.png,
// <scene>/traj.txt, cam_params.json in the scene folder or its parent. `root` may be the scene
// or a folder holding exactly one scene.
bool LooksLikeReplicaNice(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenReplicaNice(const std::filesystem::path& root,
                                         const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

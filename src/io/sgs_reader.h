#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// Replica as released by SGS-SLAM: frames/frame*.png|jpg, depths/depth*.png, optional
// semantics_id/semantic*.png (semantics_color/ holds the same ids as colours and is not read),
// traj.txt. Its configs disagree on resolution and depth scale, so the camera and the depth
// factor must come from a settings file.
bool LooksLikeSgs(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenSgs(const std::filesystem::path& root,
                                 const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

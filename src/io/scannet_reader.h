#pragma once

#include <filesystem>
#include <memory>

#include "rgbds/io/dataset.h"

namespace rgbds::io_internal {

// ScanNet as exported by its SensReader: color/<i>.jpg, depth/<i>.png (millimetres),
// pose/<i>.txt (4x4 camera-to-world; all -inf where tracking failed),
// intrinsic/intrinsic_depth.txt, optional label-filt/<i>.png (ScanNet ids, mapped to NYU40 through
// scannetv2-labels.combined.tsv). Colour is resized to the depth resolution and the depth
// intrinsics are used. Frame numbers may have gaps (exports of every n-th frame keep the original
// numbers).
bool LooksLikeScanNet(const std::filesystem::path& root);
std::unique_ptr<Dataset> OpenScanNet(const std::filesystem::path& root,
                                     const DatasetOpenOptions& options);

}  // namespace rgbds::io_internal

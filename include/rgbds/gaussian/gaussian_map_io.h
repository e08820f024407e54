#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/image_pyramid.h"

namespace rgbds {

// Save and load of the Gaussian map (gaussians.bin of the map folder, see
// rgbds/slam/map_folder.h): the model exactly (every parameter as the float32 it is in memory,
// the anchor keyframe ids, the SH degree), the mapper's camera and keyframes (id, T_world_cam,
// uses, last use, iteration added) and its training state (iteration count, densification
// statistics, sampler, totals, optimiser step and moments). Keyframe images are not saved: to
// continue training, the caller reloads each keyframe's images (from the dataset, by the frame
// the keyframe id stands for) and RestoreGaussianMapper rebuilds their pyramids. Rendering a
// saved map needs the model only (ReadGaussianMapModel).
//
// gaussians.bin: the binary container of rgbds/core/binary_file.h with magic "RGBDSGSM",
// version 4, payload (little-endian; "[T]" is a uint64 count and as many T):
//   camera: width, height (i32); fx fy cx cy k1 k2 p1 p2 k3 (f64)
//   model: SH degree (i32), [position_x f32], [position_y], [position_z], [log_radius],
//     [opacity_logit], [sh_dc] (N x 3), [sh_rest] (N x 3 x (K - 1)), [semantic] (N x 3),
//     [anchor_keyframe u32]
//   [keyframe]: id (u32), T_world_cam (the 3 x 4 top of the matrix, row-major, f64), uses,
//     last_used, added_at (i64)
//   has training state (u8); if 1: iterations (i64), [gradient_sum f32], [visible_count u32],
//     [last_visible i64], sampler state (u64 length and text), seeded, cloned, split, pruned
//     (u64), optimiser step (i64), 8 x ([first moment f32], [second moment f32]) in
//     GaussianTrainingState's slot order, [moment step i64] (version 2 on; version 1 files,
//     whose optimiser stepped every row, read as all current), [contribution_max f32],
//     [contribution_views u32], pruned by contribution (u64) (version 4 on)

inline constexpr const char* kGaussianMapFile = "gaussians.bin";

// A Gaussian map file in brief.
struct GaussianMapInfo {
  std::uint32_t format_version = 0;
  std::size_t gaussians = 0;
  std::size_t keyframes = 0;
  int sh_degree = 0;
  long long iterations = 0;  // training iterations (0 without a training state)
  bool has_training_state = false;
};

// Everything of a GaussianMapper but its images and options.
struct GaussianMapData {
  GaussianMapInfo info;
  PinholeCamera camera;  // of the keyframes' level-0 images
  GaussianModel model;   // capacity = its size
  std::vector<GaussianKeyframeState> keyframes;
  std::optional<GaussianTrainingState> training;
};

// Streams the mapper's map in gaussians.bin's layout to `out`; `name` is used in error messages.
// The mapper is not thread-safe: call this where nothing else uses it (between Step()s on the
// mapping thread, or after the thread stopped). Copies the training state first (about 18 floats
// per Gaussian). Throws rgbds::Error naming `name` when the stream fails.
GaussianMapInfo WriteGaussianMap(const GaussianMapper& mapper, std::ostream& out,
                                 const std::string& name);
// The same into `path`, atomically (see rgbds/core/atomic_file.h).
GaussianMapInfo SaveGaussianMap(const GaussianMapper& mapper, const std::filesystem::path& path);

// Reads a whole gaussians.bin. Throws rgbds::Error naming the file for a missing file, a wrong
// magic, a newer version, a truncated or corrupt file (checksum), and contents that contradict
// themselves (arrays of different lengths, an SH degree outside 0 to 3, a non-finite pose,
// duplicate keyframe ids).
GaussianMapData ReadGaussianMap(const std::filesystem::path& path);
// The model alone, for rendering a saved map (`render --map DIR`): the file is checked whole as
// above, the keyframes and training state are skipped. `camera` (may be null) receives the
// mapper's camera.
GaussianModel ReadGaussianMapModel(const std::filesystem::path& path,
                                   PinholeCamera* camera = nullptr);

// The images of a saved keyframe, supplied by the caller (e.g. reloaded from the dataset).
using GaussianKeyframeImages = std::function<ImagePyramidInput(const GaussianKeyframeState&)>;

// Restores `data` into `mapper`, which must be new (no keyframe, no Gaussian) and made with
// data.camera and the options of the saving run (the SH degree must match): every keyframe
// with its images from `images` (RestoreKeyframe, in the saved order), then the model and the
// training state (RestoreModel: training continues exactly). Throws rgbds::Error for a
// mapper that is not new, another camera, or what RestoreKeyframe / RestoreModel throw (e.g.
// images of the wrong size); exceptions of `images` pass through. On error the mapper may hold
// some of the keyframes: discard it.
void RestoreGaussianMapper(const GaussianMapData& data, const GaussianKeyframeImages& images,
                           GaussianMapper* mapper);

}  // namespace rgbds

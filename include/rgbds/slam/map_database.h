#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/map_folder.h"

namespace rgbds::slam {

// Save and load of the sparse map (sparse.bin of the map folder, see map_folder.h): everything
// relocalisation, local mapping and loop closing need to carry on from a saved map, and the poses
// of every keyframe, culled ones included.
//
// Saved: the map's id counters and root; each FrameCalibration the keyframes use (camera, RGB-D
// intrinsics, bounds, depth threshold, ORB scale tables); every good keyframe (ids, frame index,
// timestamp, T_cam_world, its FrameFeatures: keypoints with every cv::KeyPoint field, undistorted
// positions, depth, u_right, descriptors and thumbnail; its map point per keypoint; spanning-tree
// parent and children; loop edges; covisibility weights and their order); every culled keyframe
// whose parent chain leads to a good one, with the same record (its T_cam_parent makes
// Map::KeyFramePose reproduce the poses of frames and Gaussians referenced to it); every good map
// point (id, first keyframe, p_world, descriptor, normal, distance range, reference keyframe,
// observation count, visible and found counters, observations); and which vocabulary the bags of
// words came from (its word count and Fingerprint()).
// Not saved: keyframe images (frame_index lets a caller reload them), bags of words (recomputed
// from the vocabulary given at load, which also rebuilds the keyframe database), the feature grids
// (rebuilt from the positions), scratch marks, culled keyframes of an abandoned map (one that
// Map::Clear emptied) and bad map points.
//
// sparse.bin: the binary container of rgbds/core/binary_file.h with magic "RGBDSSPM", version 1,
// payload (all little-endian; ids int64, -1 for none; poses as the 3 x 4 top of the matrix,
// row-major, float64; "[T]" is a uint64 count and as many T):
//   vocabulary fingerprint u64, vocabulary words u64
//   next keyframe id, next map point id, first keyframe id
//   [calibration]: width, height (i32); fx fy cx cy k1 k2 p1 p2 k3 (f64); intrinsics fx fy cx cy
//     bf (f64); bounds min_x min_y max_x max_y (f32); th_depth (f64); levels (i32); scale_factor,
//     log_scale_factor (f64); [scale_factors f32], [level_sigma2 f32], [inverse_level_sigma2 f32]
//   [keyframe] by id: id, frame_id, frame_index (u64), timestamp (f64), bad (u8), calibration
//     index (u32), T_cam_world, T_cam_parent, parent id, [child id], [loop edge id],
//     [covisible id, weight (i32)] by id, [covisible id] by weight; features: keypoint count N,
//     N x (x y size angle response f32, octave class_id i32), N x (undistorted x y, depth, u_right
//     f32), descriptor width W (u32) and N x W bytes, thumbnail rows, cols (i32) and rows x cols
//     f32; N x map point id
//   [map point] by id: id, first keyframe id, p_world (3 f64), has descriptor (u8) and 32 bytes,
//     normal (3 f64), min and max distance (f64), reference keyframe id, observation count,
//     visible, found (i32), [keyframe id, keypoint index (i32)]

inline constexpr const char* kSparseMapFile = "sparse.bin";

// A sparse map file in brief: what SaveSparseMap wrote or LoadSparseMap read.
struct SparseMapInfo {
  std::uint32_t format_version = 0;
  std::size_t keyframes = 0;  // good ones
  std::size_t culled_keyframes = 0;
  std::size_t map_points = 0;
  std::int64_t next_keyframe_id = 0;
  std::int64_t next_point_id = 0;
  std::optional<PinholeCamera> camera;  // of the first calibration (none for an empty map)
  // The vocabulary the map was saved with (0, 0: none).
  std::uint64_t vocabulary_fingerprint = 0;
  std::uint64_t vocabulary_words = 0;
  // Load only: the bags of words come from a vocabulary other than the saved one (or there is
  // none now while there was one then). The map is usable; `warnings` says what follows.
  bool vocabulary_mismatch = false;
  std::vector<std::string> warnings;  // load only; each is also logged as a warning
};

// Writes the sparse map in sparse.bin's layout to `out`; `name` is used in error messages.
// `vocabulary` (may be null): the one the keyframes' bags of words came from, recorded so that a
// load can tell whether its vocabulary is the same. Takes the map's read lock while it encodes
// the map into memory and writes without it, so the caller must hold none of the map's locks;
// other threads may go on reading, and writers wait for the encoding only (a few milliseconds
// per hundred keyframes). Links to keyframes that are not saved (of an abandoned map) are left
// out, with a logged warning. Throws rgbds::Error naming `name` when the stream fails, or for
// features whose arrays disagree in length.
SparseMapInfo WriteSparseMap(const Map& map, const features::Vocabulary* vocabulary,
                             std::ostream& out, const std::string& name);
// The same into `path`, atomically (see rgbds/core/atomic_file.h).
SparseMapInfo SaveSparseMap(const Map& map, const features::Vocabulary* vocabulary,
                            const std::filesystem::path& path);

// Loads `path` into `map`, which must be empty (no keyframe, culled or good, and no point; the
// id counters only go up). Keyframes get bags of words from `vocabulary` (null: none, so the
// database stays empty: relocalisation then ranks keyframes by thumbnail and loop closing finds
// no candidate) and enter the keyframe database; covisibility, the spanning tree and loop edges
// are as saved. A vocabulary other than the saved one still loads (the bags are recomputed with
// it) but is reported in `vocabulary_mismatch` and `warnings` and logged. The file is parsed and
// checked whole before the map is touched, so on error the map stays empty. Takes the map's
// write lock at the end (the caller must hold none of its locks). Throws rgbds::Error naming the
// file for a missing file, a wrong magic, a newer version, a truncated or corrupt file (checksum)
// and contents that contradict themselves (a link to a keyframe or point not in the file, an
// observation of a keypoint the keyframe lacks), and for a map that is not empty.
SparseMapInfo LoadSparseMap(const std::filesystem::path& path,
                            const features::Vocabulary* vocabulary, Map* map);

// --- The map folder (map_folder.h) ---

// The folder entry for sparse.bin (WriteSparseMap); it records the counts "keyframes",
// "culled_keyframes", "map_points", "next_keyframe_id" and "next_point_id", the camera and the
// vocabulary in the manifest. `map` and `vocabulary` must outlive the entry.
MapFolderFile SparseMapFile(const Map& map, const features::Vocabulary* vocabulary);

// Saves the map folder with sparse.bin and `more_files` (e.g. gaussians.bin), replacing a
// previous one only once the new one is complete (SaveMapFolder). For example, with a Gaussian
// map (rgbds/gaussian/gaussian_map_io.h):
//   slam::SaveMapDatabase(run / "map", map, vocabulary,
//       {{kGaussianMapFile, [&](std::ostream& out, slam::MapManifest* manifest) {
//          const GaussianMapInfo info = WriteGaussianMap(mapper, out, kGaussianMapFile);
//          manifest->counts["gaussians"] = static_cast<std::int64_t>(info.gaussians);
//        }}});
MapManifest SaveMapDatabase(const std::filesystem::path& folder, const Map& map,
                            const features::Vocabulary* vocabulary,
                            const std::vector<MapFolderFile>& more_files = {});

// Checks the folder (ReadMapFolder: manifest, sizes, checksums) and loads its sparse.bin into
// `map` (LoadSparseMap). `manifest` (may be null) receives the manifest. Throws rgbds::Error as
// those do.
SparseMapInfo LoadMapDatabase(const std::filesystem::path& folder,
                              const features::Vocabulary* vocabulary, Map* map,
                              MapManifest* manifest = nullptr);

}  // namespace rgbds::slam

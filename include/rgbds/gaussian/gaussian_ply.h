#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

#include "rgbds/gaussian/gaussian_model.h"

namespace rgbds {

// The standard 3D Gaussian Splatting PLY (the layout of the 3DGS reference code, read by SIBR,
// SuperSplat and most splat viewers), plus this project's semantic colour.
//
// Written layout: binary little-endian, one `vertex` element, every property float32, in order
//   x y z nx ny nz f_dc_0 f_dc_1 f_dc_2 f_rest_0 .. f_rest_44 opacity scale_0 scale_1 scale_2
//   rot_0 rot_1 rot_2 rot_3 sem_0 sem_1 sem_2
// with normals 0, opacity the logit, scale_0..2 all equal to log_radius (isotropic), rot the
// identity quaternion w-first (rot_0 = 1), f_dc the model's sh_dc (colour = 0.5 + C0 * f_dc),
// f_rest channel-major (f_rest_0..14 red bands 1..15, 15..29 green, 30..44 blue), zero beyond the
// model's degree: all 45 are always written because SIBR expects them. sem_0..2 is the semantic
// colour in [0, 1]. A `comment sh_degree D` header line records the model's degree so that a map
// reads back at the degree it was trained with (other readers ignore comments).

// Writes `model` (every parameter but anchor_keyframe) to `path` atomically: the data goes to a
// temporary file beside it that is renamed over `path` only once complete, so an interrupted
// write never leaves a broken map. Throws rgbds::Error for an unwritable path or a model whose
// arrays disagree in size.
void WriteGaussianPly(const std::filesystem::path& path, const GaussianModel& model);

// The same layout with the colour fields holding the semantic colour (f_dc = (sem - 0.5) / C0,
// f_rest 0), so that common splat viewers show the semantic map (gaussians_semantic.ply).
void WriteSemanticGaussianPly(const std::filesystem::path& path, const GaussianModel& model);

// The header WriteGaussianPly writes for `vertex_count` Gaussians of degree `sh_degree`.
std::string GaussianPlyHeader(std::size_t vertex_count, int sh_degree);

struct GaussianPlyReadOptions {
  // SH degree of the returned model, 0..3; -1: the degree recorded in the file (its
  // `comment sh_degree D`, else the one its f_rest count implies: 0, 9, 24, 45 -> 0..3). Bands
  // the file lacks are zero; bands above the chosen degree are dropped.
  int sh_degree = -1;
  // Capacity (max_size) of the returned model; 0: exactly the file's Gaussian count. A file with
  // more Gaussians than a non-zero capacity is an error.
  std::size_t max_size = 0;
};

// What ReadGaussianPly found besides the parameters.
struct GaussianPlyInfo {
  int file_sh_degree = 0;     // the file's degree: its `comment sh_degree D`, else its f_rest count
  bool has_semantic = false;  // sem_0..2 present (else the semantic colour is 0)
  std::size_t anisotropic_count = 0;  // Gaussians whose scale_0..2 differ (mean log used)
};

// Reads a 3DGS PLY: format ascii or binary_little_endian, the vertex properties in any order
// (unknown ones, e.g. normals and rotations, are skipped; elements other than `vertex` are
// ignored). Required: x y z f_dc_0..2 opacity scale_0..2; f_rest_* (0, 9, 24 or 45 of them) and
// sem_0..2 are optional. Required and optional values may be float32 or float64 (doubles are
// narrowed to float, since some converters write them); any other type is an error. The model is
// isotropic: when scale_0..2 differ by more than 1e-5 (in log units) the mean of the three logs
// is the log_radius and the rotation is dropped; how many Gaussians that affected is logged once
// as a warning and returned in `info`. anchor_keyframe is 0.
//
// Throws rgbds::Error naming the file for: a missing or unreadable file, an empty file, a file
// that is not PLY, a big-endian body (unsupported), no vertex element, a missing required
// property, a property of the wrong type, a list property in the vertex element, an f_rest count
// other than 0/9/24/45, a truncated body ("body holds 123 of 1000 vertices"), an unparsable ascii
// value and a non-finite value.
GaussianModel ReadGaussianPly(const std::filesystem::path& path,
                              const GaussianPlyReadOptions& options = {},
                              GaussianPlyInfo* info = nullptr);

}  // namespace rgbds

#pragma once

#include <Eigen/Core>

#include "scene.h"

namespace rgbds::synth {

// Where a ray met a surface, in the surface's texture frame (the object frame of an object, the
// world frame of the room). Textures are functions of this point only, so every view of a surface
// point sees the same albedo.
struct SurfacePoint {
  Eigen::Vector3f p_texture;  // metres
  // Planar faces: the two in-plane coordinates (metres) and the half sizes of the face along them.
  // Cylinder sides: arc length and height. Unused for spheres.
  Eigen::Vector2f face_uv = Eigen::Vector2f::Zero();
  Eigen::Vector2f face_half_size = Eigen::Vector2f::Zero();
  int face = 0;  // which face of the shape (box: 2 * axis + positive side; cylinder: 0 side, 1 cap)
  float radius = 0.0f;  // spheres: radius (the checker cell follows it)
};

// Diffuse albedo in [0, 1] of `material` at `surface`: multi-scale value noise mixed with
// sharp-edged patterns (tiles, planks, random rectangles, checkers) so that corner detectors find
// features at many scales.
Eigen::Array3f Albedo(const Material& material, const SurfacePoint& surface);

// The smooth style: the material's base colour modulated by 3D fractal noise of the surface
// point (features ~5-50 cm across, no sharp edge), per channel slightly differently.
// `soft`: features ~40 cm and up, contrast about 60 % of the smooth style's.
Eigen::Array3f SmoothAlbedo(const Material& material, const SurfacePoint& surface,
                            bool soft = false);

// Smooth value noise in [0, 1) on a unit lattice, and its fractal sum over `octaves` octaves.
float ValueNoise2(float x, float y, std::uint32_t seed);
float ValueNoise3(float x, float y, float z, std::uint32_t seed);
float FractalNoise2(float x, float y, int octaves, std::uint32_t seed);
float FractalNoise3(float x, float y, float z, int octaves, std::uint32_t seed);

}  // namespace rgbds::synth

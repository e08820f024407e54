#include "texture.h"

#include <algorithm>
#include <cmath>

#include "hash.h"

namespace rgbds::synth {
namespace {

inline int FloorToInt(float x) {
  const int i = static_cast<int>(x);
  return (x < static_cast<float>(i)) ? i - 1 : i;
}

inline float Smooth(float t) { return t * t * (3.0f - 2.0f * t); }

inline float Fraction(float x) { return x - static_cast<float>(FloorToInt(x)); }

inline Eigen::Array3f Mix(const Eigen::Array3f& a, const Eigen::Array3f& b, float t) {
  return a + (b - a) * t;
}

// Checker parity of the cell of (x, y) on a lattice of size `cell`.
inline bool Checker(float x, float y, float cell) {
  return ((FloorToInt(x / cell) + FloorToInt(y / cell)) & 1) != 0;
}

// A random axis-aligned rectangle inside each cell of a lattice of size `cell` (present with
// probability `fill`). Returns the rectangle's random value in [0, 1) when (x, y) lies inside it
// and -1 otherwise. Rectangles give sharp corners at the scale of the lattice.
float InsetRectangle(float x, float y, float cell, float fill, std::uint32_t seed) {
  const float cell_x = x / cell;
  const float cell_y = y / cell;
  const int ix = FloorToInt(cell_x);
  const int iy = FloorToInt(cell_y);
  if (LatticeUnit(ix, iy, 0, seed) >= fill) return -1.0f;
  const float u = cell_x - static_cast<float>(ix);
  const float v = cell_y - static_cast<float>(iy);
  const float u0 = 0.06f + 0.34f * LatticeUnit(ix, iy, 1, seed);
  const float u1 = 0.94f - 0.34f * LatticeUnit(ix, iy, 2, seed);
  const float v0 = 0.06f + 0.34f * LatticeUnit(ix, iy, 3, seed);
  const float v1 = 0.94f - 0.34f * LatticeUnit(ix, iy, 4, seed);
  if (u < u0 || u > u1 || v < v0 || v > v1) return -1.0f;
  return LatticeUnit(ix, iy, 5, seed);
}

// Fine multiplicative grain shared by all surfaces: detail at 1-2 cm that a dense map can learn.
inline float Grain(float x, float y, std::uint32_t seed) {
  return 0.92f + 0.16f * ValueNoise2(x * 70.0f, y * 70.0f, seed ^ 0x9a3cU);
}

Eigen::Array3f Parquet(const Material& m, float s, float t) {
  constexpr float kTile = 0.48f;
  constexpr float kPlanksPerTile = 4.0f;
  constexpr float kGap = 0.004f;
  const int tile_x = FloorToInt(s / kTile);
  const int tile_y = FloorToInt(t / kTile);
  const float in_tile_s = s - static_cast<float>(tile_x) * kTile;
  const float in_tile_t = t - static_cast<float>(tile_y) * kTile;
  // Alternate plank directions from tile to tile (a basket-weave parquet).
  const bool along_s = ((tile_x + tile_y) & 1) == 0;
  const float along = along_s ? in_tile_s : in_tile_t;
  const float across = along_s ? in_tile_t : in_tile_s;
  const float plank_width = kTile / kPlanksPerTile;
  const int plank = FloorToInt(across / plank_width);
  const float in_plank = across - static_cast<float>(plank) * plank_width;

  const float tone = LatticeUnit(tile_x, tile_y, plank, m.seed);
  Eigen::Array3f colour = Mix(m.accent, m.base, 0.35f + 0.65f * tone);
  const float warp = FractalNoise2(along * 4.0f, in_plank * 25.0f, 2, m.seed + 7U);
  const float grain_line = Fraction(along * 9.0f + warp * 3.0f + tone * 5.0f);
  colour *= (grain_line < 0.18f) ? 0.86f : 1.0f;
  const bool in_gap = in_plank < kGap || in_tile_s < kGap || in_tile_t < kGap;
  if (in_gap) colour = m.accent * 0.45f;
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f Wallpaper(const Material& m, float s, float t) {
  Eigen::Array3f colour = m.base * (0.86f + 0.24f * FractalNoise2(s * 1.3f, t * 1.3f, 3, m.seed));
  const float large = InsetRectangle(s, t, 0.36f, 0.6f, m.seed + 1U);
  if (large >= 0.0f) colour = Mix(colour, m.accent, 0.3f + 0.45f * large);
  const float small = InsetRectangle(s + 0.045f, t + 0.02f, 0.09f, 0.4f, m.seed + 2U);
  if (small >= 0.0f) colour *= (small < 0.5f) ? 0.68f : 1.22f;
  // Vertical pin stripes, as on printed wallpaper.
  if (Fraction(s / 0.2f) < 0.06f) colour *= 0.85f;
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f CeilingPanels(const Material& m, float s, float t) {
  constexpr float kPanel = 0.6f;
  constexpr float kFrame = 0.02f;
  const int panel_x = FloorToInt(s / kPanel);
  const int panel_y = FloorToInt(t / kPanel);
  const float in_s = s - static_cast<float>(panel_x) * kPanel;
  const float in_t = t - static_cast<float>(panel_y) * kPanel;
  if (in_s < kFrame || in_t < kFrame) return m.accent * Grain(s, t, m.seed);
  Eigen::Array3f colour = m.base * (0.9f + 0.12f * LatticeUnit(panel_x, panel_y, 0, m.seed));
  const float speck = InsetRectangle(s, t, 0.05f, 0.3f, m.seed + 3U);
  if (speck >= 0.0f) colour *= 0.7f + 0.15f * speck;
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f Wood(const Material& m, float s, float t) {
  constexpr float kPlankWidth = 0.1f;
  const int row = FloorToInt(t / kPlankWidth);
  const float in_row = t - static_cast<float>(row) * kPlankWidth;
  const float joint_offset = 0.7f * LatticeUnit(row, 0, 0, m.seed);
  const float along = s + joint_offset;
  const int segment = FloorToInt(along / 0.62f);
  const float in_segment = along - static_cast<float>(segment) * 0.62f;

  const float tone = LatticeUnit(row, segment, 1, m.seed);
  Eigen::Array3f colour = Mix(m.accent, m.base, 0.5f + 0.5f * tone);
  const float warp = FractalNoise2(s * 3.0f, t * 12.0f, 3, m.seed + 11U);
  const float ring = Fraction(in_row * 30.0f + warp * 4.0f + tone * 3.0f);
  colour *= (ring < 0.22f) ? 0.78f : 1.0f;
  if (ValueNoise2(s * 9.0f, t * 9.0f, m.seed + 5U) > 0.86f) colour = m.accent * 0.7f;  // knots
  if (in_row < 0.003f || in_segment < 0.003f) colour = m.accent * 0.4f;
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f Metal(const Material& m, float s, float t) {
  Eigen::Array3f colour = m.base * (0.8f + 0.4f * ValueNoise2(s * 50.0f, t * 4.0f, m.seed));
  if (Fraction(t / 0.15f) < 0.08f) colour = m.accent;
  return colour;
}

Eigen::Array3f Cabinet(const Material& m, float s, float t, const Eigen::Vector2f& half) {
  // Drawer fronts ~0.2 m high stacked over the face, each with a handle.
  const float height = 2.0f * half.y();
  const int drawers = std::max(1, static_cast<int>(std::lround(height / 0.2f)));
  const float drawer_height = height / static_cast<float>(drawers);
  const float from_bottom = t + half.y();
  const int drawer = std::clamp(FloorToInt(from_bottom / drawer_height), 0, drawers - 1);
  const float in_drawer = from_bottom - static_cast<float>(drawer) * drawer_height;

  Eigen::Array3f colour = m.base * (0.9f + 0.15f * FractalNoise2(s * 3.0f, t * 3.0f, 2, m.seed));
  const float sticker = InsetRectangle(s, t, 0.15f, 0.3f, m.seed + 1U);
  if (sticker >= 0.0f) colour = Mix(colour, m.accent, 0.4f + 0.4f * sticker);
  if (Checker(s, t, 0.03f) && sticker >= 0.0f && sticker < 0.3f) colour *= 0.75f;
  const bool gap = in_drawer < 0.008f || std::abs(s) > half.x() - 0.01f;
  const bool handle = std::abs(s) < 0.05f && std::abs(in_drawer - 0.72f * drawer_height) < 0.012f;
  if (gap || handle) colour = m.accent * 0.5f;
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f Ball(const Material& m, const Eigen::Vector3f& p, float radius) {
  const float cell = 0.55f * radius;
  const int parity = FloorToInt(p.x() / cell) + FloorToInt(p.y() / cell) + FloorToInt(p.z() / cell);
  Eigen::Array3f colour = (parity & 1) ? m.accent : m.base;
  const float n = FractalNoise3(p.x() * 25.0f, p.y() * 25.0f, p.z() * 25.0f, 2, m.seed);
  return colour * (0.85f + 0.3f * n);
}

Eigen::Array3f Vase(const Material& m, float s, float t) {
  constexpr float kBand = 0.05f;
  const int band = FloorToInt(t / kBand);
  const float kind = LatticeUnit(band, 0, 0, m.seed);
  Eigen::Array3f colour;
  if (kind < 0.35f) {
    colour = m.base;
  } else if (kind < 0.6f) {
    colour = m.accent;
  } else {
    colour = Checker(s, t, 0.025f) ? m.base : m.accent;
  }
  return colour * Grain(s, t, m.seed);
}

Eigen::Array3f Fabric(const Material& m, float s, float t) {
  Eigen::Array3f colour = m.base * (Checker(s, t, 0.012f) ? 0.9f : 1.08f);
  const bool stripe_s = Fraction(s / 0.12f) < 0.16f;
  const bool stripe_t = Fraction(t / 0.12f) < 0.16f;
  if (stripe_s || stripe_t) colour = Mix(colour, m.accent, (stripe_s && stripe_t) ? 0.8f : 0.5f);
  return colour * (0.85f + 0.3f * FractalNoise2(s * 8.0f, t * 8.0f, 3, m.seed));
}

Eigen::Array3f Painting(const Material& m, const SurfacePoint& surface) {
  constexpr float kFrame = 0.03f;
  const float s = surface.face_uv.x();
  const float t = surface.face_uv.y();
  const Eigen::Vector2f& half = surface.face_half_size;
  // Only the large face facing the room carries the canvas; the rest is frame.
  const bool canvas = half.x() > 0.1f && half.y() > 0.1f && std::abs(s) < half.x() - kFrame &&
                      std::abs(t) < half.y() - kFrame;
  if (!canvas) return m.accent * (0.8f + 0.4f * ValueNoise2(s * 40.0f, t * 40.0f, m.seed));

  static const Eigen::Array3f kColours[] = {
      {0.85f, 0.12f, 0.10f}, {0.95f, 0.80f, 0.12f}, {0.10f, 0.25f, 0.70f},
      {0.08f, 0.08f, 0.08f}, {0.15f, 0.60f, 0.30f}, {0.95f, 0.55f, 0.15f},
  };
  Eigen::Array3f colour = m.base;
  const float cells[] = {0.22f, 0.09f, 0.035f};
  for (int level = 0; level < 3; ++level) {
    const float r = InsetRectangle(s, t, cells[level], 0.55f, m.seed + 17U * (level + 1));
    if (r >= 0.0f) colour = kColours[static_cast<int>(r * 6.0f) % 6];
  }
  return colour * (0.9f + 0.2f * FractalNoise2(s * 20.0f, t * 20.0f, 2, m.seed));
}

Eigen::Array3f Rug(const Material& m, float s, float t, const Eigen::Vector2f& half) {
  const float to_edge = std::min(half.x() - std::abs(s), half.y() - std::abs(t));
  Eigen::Array3f colour;
  if (to_edge < 0.18f) {
    const int band = FloorToInt(to_edge / 0.045f);
    colour = (band & 1) ? m.accent : m.base;
    if (band == 1 && Checker(s + t, s - t, 0.04f)) colour = m.accent * 0.4f;
  } else {
    // Diamonds on the diagonals, with a finer diamond inside every other one.
    const bool coarse = Checker(s + t, s - t, 0.2f);
    const bool fine = Checker(s + t, s - t, 0.05f);
    colour = coarse ? m.base : (fine ? m.accent : m.base * 0.6f);
  }
  return colour * (0.85f + 0.3f * FractalNoise2(s * 30.0f, t * 30.0f, 2, m.seed));
}

}  // namespace

float ValueNoise2(float x, float y, std::uint32_t seed) {
  const int ix = FloorToInt(x);
  const int iy = FloorToInt(y);
  const float fx = Smooth(x - static_cast<float>(ix));
  const float fy = Smooth(y - static_cast<float>(iy));
  const float v00 = LatticeUnit(ix, iy, 0, seed);
  const float v10 = LatticeUnit(ix + 1, iy, 0, seed);
  const float v01 = LatticeUnit(ix, iy + 1, 0, seed);
  const float v11 = LatticeUnit(ix + 1, iy + 1, 0, seed);
  const float bottom = v00 + (v10 - v00) * fx;
  const float top = v01 + (v11 - v01) * fx;
  return bottom + (top - bottom) * fy;
}

float ValueNoise3(float x, float y, float z, std::uint32_t seed) {
  const int ix = FloorToInt(x);
  const int iy = FloorToInt(y);
  const int iz = FloorToInt(z);
  const float fx = Smooth(x - static_cast<float>(ix));
  const float fy = Smooth(y - static_cast<float>(iy));
  const float fz = Smooth(z - static_cast<float>(iz));
  float layers[2];
  for (int dz = 0; dz < 2; ++dz) {
    const float v00 = LatticeUnit(ix, iy, iz + dz, seed);
    const float v10 = LatticeUnit(ix + 1, iy, iz + dz, seed);
    const float v01 = LatticeUnit(ix, iy + 1, iz + dz, seed);
    const float v11 = LatticeUnit(ix + 1, iy + 1, iz + dz, seed);
    const float bottom = v00 + (v10 - v00) * fx;
    const float top = v01 + (v11 - v01) * fx;
    layers[dz] = bottom + (top - bottom) * fy;
  }
  return layers[0] + (layers[1] - layers[0]) * fz;
}

float FractalNoise2(float x, float y, int octaves, std::uint32_t seed) {
  float sum = 0.0f;
  float amplitude = 1.0f;
  float total = 0.0f;
  for (int octave = 0; octave < octaves; ++octave) {
    sum += amplitude * ValueNoise2(x, y, seed + static_cast<std::uint32_t>(octave) * 101U);
    total += amplitude;
    amplitude *= 0.5f;
    // A non-integer lacunarity keeps the octaves' lattices from lining up.
    x *= 2.03f;
    y *= 2.03f;
  }
  return sum / total;
}

float FractalNoise3(float x, float y, float z, int octaves, std::uint32_t seed) {
  float sum = 0.0f;
  float amplitude = 1.0f;
  float total = 0.0f;
  for (int octave = 0; octave < octaves; ++octave) {
    sum += amplitude * ValueNoise3(x, y, z, seed + static_cast<std::uint32_t>(octave) * 101U);
    total += amplitude;
    amplitude *= 0.5f;
    x *= 2.03f;
    y *= 2.03f;
    z *= 2.03f;
  }
  return sum / total;
}

Eigen::Array3f SmoothAlbedo(const Material& surface_material, const SurfacePoint& surface,
                            bool soft) {
  Material material = surface_material;
  material.seed += static_cast<std::uint32_t>(surface.face) * 0x9e37U;
  // The coarsest octave ~25 cm (soft: ~40 cm).
  const Eigen::Vector3f p = surface.p_texture * (soft ? 2.5f : 4.0f);
  const float shade = FractalNoise3(p.x(), p.y(), p.z(), 4, material.seed);
  const float tint = FractalNoise3(p.x() + 17.0f, p.y(), p.z(), 3, material.seed ^ 0x5bd1U);
  const float contrast = soft ? 0.8f : 1.3f;
  Eigen::Array3f albedo = material.base * (1.0f - 0.5f * contrast + contrast * shade);
  albedo.x() *= 0.85f + 0.3f * tint;
  albedo.z() *= 1.15f - 0.3f * tint;
  return albedo.cwiseMax(0.0f).cwiseMin(1.0f);
}

Eigen::Array3f Albedo(const Material& surface_material, const SurfacePoint& surface) {
  // Opposite faces of a box share their in-plane coordinates: a per-face phase keeps them distinct.
  Material material = surface_material;
  material.seed += static_cast<std::uint32_t>(surface.face) * 0x9e37U;
  const float s = surface.face_uv.x();
  const float t = surface.face_uv.y();
  Eigen::Array3f albedo = material.base;
  switch (material.pattern) {
    case Pattern::kParquet:
      albedo = Parquet(material, s, t);
      break;
    case Pattern::kWallpaper:
      albedo = Wallpaper(material, s, t);
      break;
    case Pattern::kCeilingPanels:
      albedo = CeilingPanels(material, s, t);
      break;
    case Pattern::kWood:
      albedo = Wood(material, s, t);
      break;
    case Pattern::kMetal:
      albedo = Metal(material, s, t);
      break;
    case Pattern::kCabinet:
      albedo = Cabinet(material, s, t, surface.face_half_size);
      break;
    case Pattern::kBall:
      albedo = Ball(material, surface.p_texture, surface.radius);
      break;
    case Pattern::kVase:
      albedo = Vase(material, s, t);
      break;
    case Pattern::kFabric:
      albedo = Fabric(material, s, t);
      break;
    case Pattern::kPainting:
      albedo = Painting(material, surface);
      break;
    case Pattern::kRug:
      albedo = Rug(material, s, t, surface.face_half_size);
      break;
  }
  return albedo.cwiseMax(0.0f).cwiseMin(1.0f);
}

}  // namespace rgbds::synth

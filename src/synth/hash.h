#pragma once

#include <cmath>
#include <cstdint>

namespace rgbds::synth {

// Counter-based randomness: every random value is a pure function of (seed, frame, pixel, ...), so
// the output does not depend on the order in which OpenMP threads visit pixels.

// The splitmix64 finaliser: a bijective 64-bit mixer with good avalanche behaviour.
inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::uint64_t Hash(std::uint64_t a, std::uint64_t b) { return Mix64(Mix64(a) ^ b); }
inline std::uint64_t Hash(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return Mix64(Hash(a, b) ^ c);
}
inline std::uint64_t Hash(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t d) {
  return Mix64(Hash(a, b, c) ^ d);
}

// The top 24 bits as a float in [0, 1): exact in single precision.
inline float ToUnitFloat(std::uint64_t bits) {
  return static_cast<float>(bits >> 40) * (1.0f / 16777216.0f);
}
// The top 53 bits as a double in [0, 1).
inline double ToUnitDouble(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

// Two independent standard normal variates from two independent hashes (Box-Muller).
struct NormalPair {
  double first;
  double second;
};
inline NormalPair ToStandardNormalPair(std::uint64_t bits_a, std::uint64_t bits_b) {
  constexpr double kTwoPi = 6.283185307179586;
  const double u1 = 1.0 - ToUnitDouble(bits_a);  // (0, 1]: log stays finite
  const double angle = kTwoPi * ToUnitDouble(bits_b);
  const double radius = std::sqrt(-2.0 * std::log(u1));
  return {radius * std::cos(angle), radius * std::sin(angle)};
}

// A cheap 32-bit lattice hash for procedural textures, which need millions of lookups per frame.
inline std::uint32_t LatticeHash(std::int32_t x, std::int32_t y, std::int32_t z,
                                 std::uint32_t seed) {
  std::uint32_t h = seed * 0x27d4eb2dU;
  h ^= static_cast<std::uint32_t>(x) * 0x8da6b343U;
  h ^= static_cast<std::uint32_t>(y) * 0xd8163841U;
  h ^= static_cast<std::uint32_t>(z) * 0xcb1ab31fU;
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}

inline float LatticeUnit(std::int32_t x, std::int32_t y, std::int32_t z, std::uint32_t seed) {
  return static_cast<float>(LatticeHash(x, y, z, seed) >> 8) * (1.0f / 16777216.0f);
}

}  // namespace rgbds::synth

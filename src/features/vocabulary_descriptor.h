#pragma once

// 256-bit descriptors as four 64-bit words, shared by the vocabulary's training and look-up.

#include <array>
#include <cstdint>
#include <cstring>

namespace rgbds::features {

// The 32 descriptor bytes in memory order (memcpy both ways, so that bytes survive a round trip
// on any endianness; Hamming distance does not depend on the bit order).
using PackedDescriptor = std::array<std::uint64_t, 4>;

inline PackedDescriptor Pack(const std::uint8_t* bytes) {
  PackedDescriptor packed;
  std::memcpy(packed.data(), bytes, sizeof(packed));
  return packed;
}

inline void Unpack(const PackedDescriptor& packed, std::uint8_t* bytes) {
  std::memcpy(bytes, packed.data(), sizeof(packed));
}

inline int Distance(const PackedDescriptor& a, const PackedDescriptor& b) {
  // Written out with a 64-bit sum: see HammingDistance in feature_matching.h for why not a loop
  // into an int.
  const std::uint64_t distance = static_cast<std::uint64_t>(__builtin_popcountll(a[0] ^ b[0])) +
                                 static_cast<std::uint64_t>(__builtin_popcountll(a[1] ^ b[1])) +
                                 static_cast<std::uint64_t>(__builtin_popcountll(a[2] ^ b[2])) +
                                 static_cast<std::uint64_t>(__builtin_popcountll(a[3] ^ b[3]));
  return static_cast<int>(distance);
}

}  // namespace rgbds::features

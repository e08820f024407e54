#pragma once

#include <cstring>
#include <vector>

namespace rgbds::test {

// Whether two arrays hold the same bytes (NaNs and signed zeros included). Empty arrays compare
// equal without touching their storage: memcmp of a null pointer is undefined even for 0 bytes.
template <typename T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

}  // namespace rgbds::test

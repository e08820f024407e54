// libFuzzer target: the 3DGS PLY reader and the sparse map's PLY header parser. Any input must
// read or throw rgbds::Error; the capacity bounds the model, as `render --map` bounds it by the
// settings' Gaussian budget.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = rgbds::fuzz::WriteInput("map.ply", data, size);
  rgbds::GaussianPlyReadOptions options;
  options.max_size = 1 << 16;
  try {
    rgbds::ReadGaussianPly(path, options);
  } catch (const rgbds::Error&) {
  }
  return 0;
}

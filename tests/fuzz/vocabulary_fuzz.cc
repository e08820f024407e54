// libFuzzer target: the vocabulary loader (this project's binary format and ORB-SLAM's text
// format, told apart by the magic bytes). Any input must load or throw rgbds::Error.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = rgbds::fuzz::WriteInput("vocabulary.txt", data, size);
  try {
    rgbds::features::Vocabulary::Load(path);
  } catch (const rgbds::Error&) {
  }
  return 0;
}

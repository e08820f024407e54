// libFuzzer target: the map-database loader. The first byte picks the file: 0 the folder's
// manifest.json (ReadMapManifest), 1 sparse.bin, 2 gaussians.bin. The binary files' payload is
// the rest of the input, wrapped in a valid header and trailer (magic, version, size, checksum)
// so that the fuzzer reaches the payload decoders instead of stopping at the checksum; the
// checksum and header checks have their own tests. Any input must load or throw rgbds::Error.
#include <cstddef>
#include <cstdint>
#include <fstream>

#include "fuzz_support.h"
#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_map_io.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/map_database.h"
#include "rgbds/slam/map_folder.h"

namespace {

// The kinds of src/slam/map_database.cc and src/gaussian/gaussian_map_io.cc.
constexpr rgbds::BinaryFileKind kSparse{{'R', 'G', 'B', 'D', 'S', 'S', 'P', 'M'}, "sparse map", 1};
// The Gaussian map at its current version (3: keyframe exposures), so that every field the
// reader knows is fuzzed.
constexpr rgbds::BinaryFileKind kGaussian{
    {'R', 'G', 'B', 'D', 'S', 'G', 'S', 'M'}, "Gaussian map", 3};

std::filesystem::path WrapPayload(const char* name, const rgbds::BinaryFileKind& kind,
                                  const std::uint8_t* payload, std::size_t size) {
  const auto path = rgbds::fuzz::ScratchFolder() / name;
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  rgbds::BinaryFileWriter writer(&file, kind, path.string());
  writer.Bytes(payload, size);
  writer.Finish();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t which = data[0] % 3;
  ++data;
  --size;
  try {
    if (which == 0) {
      const auto folder = rgbds::fuzz::ScratchFolder() / "map";
      std::filesystem::create_directories(folder);
      std::ofstream(folder / rgbds::slam::kMapManifestFile, std::ios::binary | std::ios::trunc)
          .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
      rgbds::slam::ReadMapManifest(folder);
    } else if (which == 1) {
      rgbds::slam::Map map;
      rgbds::slam::LoadSparseMap(WrapPayload("sparse.bin", kSparse, data, size), nullptr, &map);
    } else {
      rgbds::ReadGaussianMap(WrapPayload("gaussians.bin", kGaussian, data, size));
    }
  } catch (const rgbds::Error&) {
  }
  return 0;
}

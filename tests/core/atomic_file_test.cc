#include "rgbds/core/atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

TEST(AtomicFile, ReplacesTheFileOnlyWhenTheWriteSucceeds) {
  const fs::path dir = fs::temp_directory_path() / ("rgbds_atomic_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path path = dir / "metrics.json";
  WriteFileAtomically(path, [](std::ostream& out) { out << "first"; });
  EXPECT_EQ(ReadAll(path), "first");
  // A writer that fails half-way leaves the earlier file untouched and no temporary behind.
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << "half";
                                     throw std::runtime_error("interrupted");
                                   }),
               std::runtime_error);
  EXPECT_EQ(ReadAll(path), "first");
  EXPECT_FALSE(fs::exists(dir / "metrics.json.tmp"));
  WriteFileAtomically(path, [](std::ostream& out) { out << "second"; });
  EXPECT_EQ(ReadAll(path), "second");
  // An unwritable destination is an error naming it.
  try {
    WriteFileAtomically(dir / "missing_folder" / "x.json", [](std::ostream& out) { out << 1; });
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("x.json"), std::string::npos);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rgbds

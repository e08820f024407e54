#include "rgbds/core/atomic_file.h"

#include <cstdint>
#include <fstream>
#include <string>
#include <system_error>

#include <fmt/format.h>

#include "rgbds/core/error.h"

namespace rgbds {

void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write) {
  const std::filesystem::path temporary = path.string() + ".tmp";
  try {
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    RGBDS_CHECK(static_cast<bool>(file), "{}: cannot write (is the folder writable?)",
                temporary.string());
    write(file);
    file.close();
    RGBDS_CHECK(!file.fail(), "{}: write failed (disk full?)", temporary.string());
    std::error_code error;
    std::filesystem::rename(temporary, path, error);
    RGBDS_CHECK(!error, "{}: cannot replace with {} ({})", path.string(), temporary.string(),
                error.message());
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
}

std::string DiskFullNote(const std::filesystem::path& path) {
  std::filesystem::path folder = path.parent_path();
  if (folder.empty()) folder = ".";
  std::error_code error;
  const std::filesystem::space_info space = std::filesystem::space(folder, error);
  constexpr std::uintmax_t kLow = 1u << 20;
  if (error || space.available >= kLow) return {};
  return fmt::format("; disk full ({} KiB free on its file system)", space.available / 1024);
}

}  // namespace rgbds

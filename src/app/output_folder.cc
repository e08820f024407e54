#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>
#include <system_error>

#include "commands.h"
#include "rgbds/core/error.h"

namespace rgbds::app {

// Peak resident memory (VmHWM of /proc/self/status) in MiB; std::nullopt where the kernel does
// not report it.
std::optional<double> PeakResidentMegabytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) != 0) continue;
    try {
      return std::stod(line.substr(6)) / 1024.0;  // the kernel reports kB
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

std::filesystem::path PrepareOutputFolder(const std::filesystem::path& out_dir) {
  std::error_code error;
  RGBDS_CHECK(
      !std::filesystem::exists(out_dir, error) || std::filesystem::is_directory(out_dir, error),
      "output folder {} is an existing file, expected a folder or a path that does not "
      "exist",
      out_dir.string());
  const std::filesystem::path renders = out_dir / "renders";
  std::filesystem::create_directories(renders, error);
  RGBDS_CHECK(!error && std::filesystem::is_directory(renders),
              "cannot create output folder {} ({})", renders.string(),
              error ? error.message() : "a file of that name exists");
  return renders;
}

void RemoveEarlierRenders(const std::filesystem::path& renders_dir) {
  static const std::regex kRenderName(R"((rgb|depth|semantic)_\d+\.(png|exr|tiff))");
  for (const auto& entry : std::filesystem::directory_iterator(renders_dir)) {
    if (entry.is_regular_file() &&
        std::regex_match(entry.path().filename().string(), kRenderName)) {
      std::filesystem::remove(entry.path());
    }
  }
}

}  // namespace rgbds::app

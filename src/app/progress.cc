#include <unistd.h>

#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "commands.h"

namespace rgbds::app {

void PrintProgress(const char* label, std::size_t done, std::size_t total,
                   const std::string& details) {
  if (total == 0) return;
  const std::string separator = details.empty() ? "" : "  ";
  if (::isatty(STDERR_FILENO) != 0) {
    // "\033[K" clears what a longer previous line left behind.
    fmt::print(stderr, "\r{}: frame {}/{}{}{}\033[K", label, done, total, separator, details);
    if (done == total) fmt::print(stderr, "\n");
  } else if (done == total || (done * 10) / total != ((done - 1) * 10) / total) {
    fmt::print(stderr, "{}: frame {}/{}{}{}\n", label, done, total, separator, details);
  }
}

}  // namespace rgbds::app

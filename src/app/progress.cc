#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

#include "commands.h"

namespace rgbds::app {

void PrintProgress(const char* label, std::size_t done, std::size_t total) {
  if (total == 0) return;
  if (::isatty(STDERR_FILENO) != 0) {
    fmt::print(stderr, "\r{}: frame {}/{}", label, done, total);
    if (done == total) fmt::print(stderr, "\n");
  } else if (done == total || (done * 10) / total != ((done - 1) * 10) / total) {
    fmt::print(stderr, "{}: frame {}/{}\n", label, done, total);
  }
}

}  // namespace rgbds::app

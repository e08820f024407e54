#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>

namespace rgbds {

// The one exception type library code throws on bad input. Its message names the file (or key),
// the offending value and what was expected, so that the CLI can print it as one actionable line.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Throws rgbds::Error with a fmt-formatted message.
template <typename... Args>
[[noreturn]] void ThrowError(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace rgbds

// RGBDS_CHECK(condition, "fmt message {}", args...): throws rgbds::Error when condition is false.
#define RGBDS_CHECK(condition, ...)     \
  do {                                  \
    if (!(condition)) {                 \
      ::rgbds::ThrowError(__VA_ARGS__); \
    }                                   \
  } while (false)

#pragma once

#include <spdlog/spdlog.h>

namespace rgbds {

// Library code logs through spdlog (never std::cout). The CLI configures sinks and level once at
// start-up; tests keep spdlog's default console logger.
enum class LogLevel { kDebug, kInfo, kWarning, kError, kOff };

void SetLogLevel(LogLevel level);

}  // namespace rgbds

#pragma once

#include <chrono>

namespace rgbds {

// The clock of every wall-time figure the tool reports (timings, speeds, progress).
using SteadyClock = std::chrono::steady_clock;

// Seconds from `start` to now.
inline double SecondsSince(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

}  // namespace rgbds

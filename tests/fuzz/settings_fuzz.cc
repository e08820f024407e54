// libFuzzer target: the settings parser (ORB-SLAM3 YAML + this project's sections). Any input must
// either parse into settings or throw rgbds::Error; anything else (a crash, another exception, a
// sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"
#include "rgbds/core/settings.h"

// Unknown keys are warnings: without this, one log line per mutated key floods the run's output.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  rgbds::SetLogLevel(rgbds::LogLevel::kOff);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    rgbds::ParseSettings(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
  } catch (const rgbds::Error&) {
  }
  return 0;
}

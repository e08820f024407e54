// libFuzzer target: the trajectory readers (TUM lines and one 4x4 matrix per line). Any input must
// read or throw rgbds::Error.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "rgbds/core/error.h"
#include "rgbds/io/trajectory_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = rgbds::fuzz::WriteInput("trajectory.txt", data, size);
  try {
    rgbds::ReadTumTrajectory(path);
  } catch (const rgbds::Error&) {
  }
  try {
    rgbds::ReadMatrixTrajectory(path);
  } catch (const rgbds::Error&) {
  }
  try {
    rgbds::Pose pose;
    rgbds::ReadMatrixPose(path, &pose);
  } catch (const rgbds::Error&) {
  }
  return 0;
}

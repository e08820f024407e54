#pragma once

// The synthetic loop at 320 x 240 and small System options, shared by the System tests
// (system_test.cc, map_store_test.cc; one test executable).

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

#include "rgbds/app/system.h"
#include "synthetic_run.h"

namespace rgbds::app::test_support {

// OpenCV's own worker pool is not what these tests are about (and is not instrumented for
// ThreadSanitizer): its parallel loops run on the calling thread, from a global test environment
// that including this header registers once per executable (an inline variable: one instance
// however many of its files include it).
class SerialOpenCvEnvironment : public ::testing::Environment {
 public:
  void SetUp() override { cv::setNumThreads(0); }
};
inline ::testing::Environment* const kSerialOpenCvEnvironment =
    ::testing::AddGlobalTestEnvironment(new SerialOpenCvEnvironment);

inline const slam::test_support::SyntheticSequence& Sequence() {
  static const slam::test_support::SyntheticSequence sequence;
  return sequence;
}

// A short, cheap run: 4 iterations per keyframe, 10 final ones, a 4-pixel seeding grid, one
// mapper thread, a fixed budget per keyframe.
inline SystemOptions TestOptions(bool sequential) {
  SystemOptions options = SystemOptions::FromSettings(Sequence().settings());
  options.tracker = slam::test_support::TestTrackerOptions(Sequence().settings());
  options.sequential = sequential;
  options.iterations_per_keyframe = 4;
  options.final_iterations = 10;
  options.final_bundle_iterations = 5;
  options.gaussian.seeding.stride = 4;
  options.gaussian.seeding.detail_stride = 0;  // a coarse, fast map
  options.gaussian.threads = 1;
  options.train_when_idle = false;
  return options;
}

}  // namespace rgbds::app::test_support

#include "rgbds/eval/evaluation_protocol.h"

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

using Frames = std::vector<std::size_t>;

TEST(EvaluationProtocol, ParsesAndNamesEveryForm) {
  for (const char* name : {"every-5", "every-1", "every-30", "all", "keyframes", "non-keyframes"}) {
    EXPECT_EQ(EvaluationProtocol::Parse(name).Name(), name);
  }
  EXPECT_EQ(EvaluationProtocol::Parse("every-7").every_n, 7);
  for (const char* bad : {"every-0", "every-", "every-x", "every-5x", "some", "", "Every-5"}) {
    EXPECT_THROW(EvaluationProtocol::Parse(bad), Error) << bad;
  }
}

TEST(EvaluationProtocol, SelectsTheFramesItsNameSays) {
  const Frames keyframes = {0, 4, 9};
  EXPECT_EQ(EvaluationProtocol::Parse("every-5").SelectFrames(12, keyframes), (Frames{0, 5, 10}));
  EXPECT_EQ(EvaluationProtocol::Parse("all").SelectFrames(3, keyframes), (Frames{0, 1, 2}));
  EXPECT_EQ(EvaluationProtocol::Parse("keyframes").SelectFrames(12, keyframes), keyframes);
  EXPECT_EQ(EvaluationProtocol::Parse("non-keyframes").SelectFrames(6, keyframes),
            (Frames{1, 2, 3, 5}));
  // Keyframe indices beyond the sequence are ignored rather than invented.
  EXPECT_EQ(EvaluationProtocol::Parse("keyframes").SelectFrames(5, {2, 50}), (Frames{2}));
}

}  // namespace
}  // namespace rgbds

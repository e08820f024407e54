#include "rgbds/core/binary_file.h"

#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace rgbds {
namespace {

constexpr BinaryFileKind kTestKind{{'R', 'G', 'B', 'D', 'S', 'T', 'S', 'T'}, "test file", 1};

BinaryFileReader RoundTrip(const std::function<void(BinaryFileWriter&)>& write) {
  std::ostringstream out;
  BinaryFileWriter writer(&out, kTestKind, "test.bin");
  write(writer);
  writer.Finish();
  const std::string bytes = out.str();
  return BinaryFileReader(std::vector<std::uint8_t>(bytes.begin(), bytes.end()), kTestKind,
                          "test.bin");
}

// Empty arrays and strings between other values: the case of the map-database fuzzer's first
// finding (memcpy of 0 bytes into an empty vector's null storage, undefined behaviour). That
// finding itself is replayed under the sanitizers from its input in tests/fuzz/regressions/ (this
// test, compiled alone, does not make UBSan report it).
TEST(BinaryFile, EmptyArraysAndStringsRoundTrip) {
  BinaryFileReader reader = RoundTrip([](BinaryFileWriter& writer) {
    writer.Array(std::vector<std::int64_t>{});
    writer.String("");
    writer.Array(std::vector<float>{1.5f, -2.0f});
    writer.U32(7);
  });
  EXPECT_TRUE(reader.Array<std::int64_t>().empty());
  EXPECT_EQ(reader.String(), "");
  EXPECT_EQ(reader.Array<float>(), (std::vector<float>{1.5f, -2.0f}));
  EXPECT_EQ(reader.U32(), 7u);
  reader.ExpectEnd();
}

}  // namespace
}  // namespace rgbds

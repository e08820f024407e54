#include "brief_pattern.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <tuple>

namespace rgbds::features {
namespace {

// FNV-1a over the pattern's coordinates, in test order.
std::uint32_t Checksum(const std::array<BriefTest, kBriefTests>& pattern) {
  std::uint32_t hash = 2166136261u;
  for (const BriefTest& test : pattern) {
    for (const std::int8_t value : {test.first_x, test.first_y, test.second_x, test.second_y}) {
      hash = (hash ^ static_cast<std::uint8_t>(value)) * 16777619u;
    }
  }
  return hash;
}

TEST(BriefPattern, IsPinned) {
  // Every descriptor, vocabulary and saved map depends on these exact tests: a change here must
  // be deliberate (and invalidates them all).
  EXPECT_EQ(Checksum(BriefPattern()), 1732529101u);
  EXPECT_EQ(&BriefPattern(), &BriefPattern());
}

TEST(BriefPattern, TestsAreDistinctAndInsideThePatch) {
  std::set<std::tuple<int, int, int, int>> seen;
  double mean_radius = 0.0;
  for (const BriefTest& test : BriefPattern()) {
    EXPECT_LE(test.first_x * test.first_x + test.first_y * test.first_y,
              kBriefPatternRadius * kBriefPatternRadius);
    EXPECT_LE(test.second_x * test.second_x + test.second_y * test.second_y,
              kBriefPatternRadius * kBriefPatternRadius);
    EXPECT_FALSE(test.first_x == test.second_x && test.first_y == test.second_y);
    EXPECT_TRUE(seen.insert({test.first_x, test.first_y, test.second_x, test.second_y}).second);
    EXPECT_EQ(seen.count({test.second_x, test.second_y, test.first_x, test.first_y}), 0u);
    seen.insert({test.second_x, test.second_y, test.first_x, test.first_y});
    mean_radius +=
        std::hypot(test.first_x, test.first_y) + std::hypot(test.second_x, test.second_y);
  }
  // Gaussian with sigma 31 / 5 = 6.2: the mean distance from the centre is sigma sqrt(pi / 2).
  mean_radius /= 2.0 * kBriefTests;
  EXPECT_NEAR(mean_radius, 6.2 * 1.2533, 0.8);
}

}  // namespace
}  // namespace rgbds::features

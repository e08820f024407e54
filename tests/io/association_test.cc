#include "rgbds/io/association.h"

#include <gtest/gtest.h>

namespace rgbds {
namespace {

using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;

TEST(Association, PairsNearestWithinLimit) {
  const std::vector<double> rgb = {0.000, 0.033, 0.066, 0.100, 0.300};
  const std::vector<double> depth = {0.005, 0.030, 0.075, 0.150};
  // 0.100 is 0.025 from 0.075 and 0.050 from 0.150: beyond 0.02, dropped; so is 0.300.
  EXPECT_EQ(AssociateTimestamps(rgb, depth, 0.02), (Pairs{{0, 0}, {1, 1}, {2, 2}}));
  // A wider limit pairs 0.100 with the depth left over (0.150) and keeps each depth once.
  EXPECT_EQ(AssociateTimestamps(rgb, depth, 0.06), (Pairs{{0, 0}, {1, 1}, {2, 2}, {3, 3}}));
}

TEST(Association, EachIndexIsUsedOnce) {
  // Two rgb frames near one depth frame: the closer wins; the other has no partner.
  const std::vector<double> rgb = {1.000, 1.010};
  const std::vector<double> depth = {1.008};
  EXPECT_EQ(AssociateTimestamps(rgb, depth, 0.02), (Pairs{{1, 0}}));
}

TEST(Association, LimitIsStrictAsInAssociatePyAndEmptyListsGiveNothing) {
  EXPECT_EQ(AssociateTimestamps({1.0}, {1.25}, 0.5), (Pairs{{0, 0}}));
  EXPECT_TRUE(AssociateTimestamps({1.0}, {1.5}, 0.5).empty());
  EXPECT_TRUE(AssociateTimestamps({}, {1.0}, 0.02).empty());
  EXPECT_TRUE(AssociateTimestamps({1.0}, {}, 0.02).empty());
}

TEST(Association, NearestTimestamp) {
  const std::vector<double> times = {1.0, 2.0, 3.0};
  EXPECT_EQ(NearestTimestamp(times, 2.4, 0.5), std::optional<std::size_t>(1));
  EXPECT_EQ(NearestTimestamp(times, 2.6, 0.5), std::optional<std::size_t>(2));
  EXPECT_EQ(NearestTimestamp(times, 2.5, 0.6), std::optional<std::size_t>(1));  // tie: earlier
  EXPECT_FALSE(NearestTimestamp(times, 2.5, 0.5).has_value());  // the limit is exclusive
  EXPECT_EQ(NearestTimestamp(times, 0.9, 0.2), std::optional<std::size_t>(0));
  EXPECT_EQ(NearestTimestamp(times, 3.1, 0.2), std::optional<std::size_t>(2));
  EXPECT_FALSE(NearestTimestamp(times, 1.5, 0.2).has_value());
  EXPECT_FALSE(NearestTimestamp({}, 1.0, 1.0).has_value());
}

}  // namespace
}  // namespace rgbds

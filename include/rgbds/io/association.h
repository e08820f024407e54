#pragma once

#include <cstddef>
#include <optional>
#include <utility>
#include <vector>

namespace rgbds {

// Timestamp association as TUM RGB-D's associate.py does it: every pair (a, b) with
// |a - b| < max_difference is a candidate; candidates are taken closest first, each index used at
// most once. Returns (index into `first`, index into `second`) pairs sorted by the first index.
// Both lists must be sorted ascending.
std::vector<std::pair<std::size_t, std::size_t>> AssociateTimestamps(
    const std::vector<double>& first, const std::vector<double>& second, double max_difference);

// The index of the timestamp in `sorted` nearest to `timestamp`, when closer than max_difference
// (ties go to the earlier one). `sorted` must be sorted ascending.
std::optional<std::size_t> NearestTimestamp(const std::vector<double>& sorted, double timestamp,
                                            double max_difference);

}  // namespace rgbds

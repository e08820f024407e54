#include "rgbds/io/association.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace rgbds {

std::vector<std::pair<std::size_t, std::size_t>> AssociateTimestamps(
    const std::vector<double>& first, const std::vector<double>& second, double max_difference) {
  struct Candidate {
    double difference;
    std::size_t first_index;
    std::size_t second_index;
  };
  std::vector<Candidate> candidates;
  for (std::size_t i = 0; i < first.size(); ++i) {
    // Sorted lists: only the window [t - max, t + max] of `second` can match.
    auto it = std::lower_bound(second.begin(), second.end(), first[i] - max_difference);
    for (; it != second.end() && *it <= first[i] + max_difference; ++it) {
      const double difference = std::abs(first[i] - *it);
      // Strictly below the limit, as associate.py and evaluate_ate.py compare.
      if (difference >= max_difference) continue;
      const std::size_t j = static_cast<std::size_t>(it - second.begin());
      candidates.push_back({difference, i, j});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return std::tie(a.difference, a.first_index, a.second_index) <
           std::tie(b.difference, b.first_index, b.second_index);
  });
  std::vector<bool> first_used(first.size(), false);
  std::vector<bool> second_used(second.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> matches;
  for (const Candidate& candidate : candidates) {
    if (first_used[candidate.first_index] || second_used[candidate.second_index]) continue;
    first_used[candidate.first_index] = true;
    second_used[candidate.second_index] = true;
    matches.emplace_back(candidate.first_index, candidate.second_index);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

std::optional<std::size_t> NearestTimestamp(const std::vector<double>& sorted, double timestamp,
                                            double max_difference) {
  const auto after = std::lower_bound(sorted.begin(), sorted.end(), timestamp);
  std::optional<std::size_t> best;
  double best_difference = max_difference;
  if (after != sorted.begin()) {
    const double difference = timestamp - *(after - 1);
    if (difference < best_difference) {
      best = static_cast<std::size_t>(after - 1 - sorted.begin());
      best_difference = difference;
    }
  }
  if (after != sorted.end()) {
    const double difference = *after - timestamp;
    if (difference < best_difference) {
      best = static_cast<std::size_t>(after - sorted.begin());
    }
  }
  return best;
}

}  // namespace rgbds

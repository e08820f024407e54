#include "brief_pattern.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "rgbds/core/units.h"

namespace rgbds::features {
namespace {

// Candidates drawn before the selection (8 per kept test).
constexpr int kCandidateTests = 2048;
// The intensity model of the selection (see BriefPattern): correlation length of the blurred
// level image in pixels, and the mean intensity ramp along the keypoint's orientation in field
// standard deviations per pixel. Chosen on TUM fr1 frame pairs (ratio-test matches consistent with
// the dominant motion); the figures vary little between 2 and 6 px, 0 and 0.15.
constexpr double kCorrelationLength = 3.0;
constexpr double kOrientationRamp = 0.05;
// The selection admits a test whose modelled correlation with every kept one is at most the
// threshold, which starts low and is raised until 256 tests pass.
constexpr double kFirstCorrelationThreshold = 0.1;
constexpr double kCorrelationThresholdStep = 0.02;

// A uniform sample in the open interval (0, 1) from the generator's raw output, whose sequence
// the standard fixes (unlike the distributions').
double OpenUniform(std::mt19937& engine) {
  return (static_cast<double>(engine()) + 0.5) / 4294967296.0;
}

struct PatternPoint {
  int x;
  int y;
};

PatternPoint DrawPoint(std::mt19937& engine) {
  const double sigma = kOrbPatchSize / 5.0;
  while (true) {
    const double radius = std::sqrt(-2.0 * std::log(OpenUniform(engine)));
    const double angle = 2.0 * kPi * OpenUniform(engine);
    const int x = static_cast<int>(std::lround(sigma * radius * std::cos(angle)));
    const int y = static_cast<int>(std::lround(sigma * radius * std::sin(angle)));
    if (x * x + y * y <= kBriefPatternRadius * kBriefPatternRadius) {
      return {x, y};
    }
  }
}

std::vector<BriefTest> DrawCandidates() {
  std::mt19937 engine(kBriefPatternSeed);
  std::vector<BriefTest> candidates;
  candidates.reserve(kCandidateTests);
  // A test and its swap carry the same information (one bit is the other's complement, bar
  // ties), so both orders count as the same test.
  std::set<std::tuple<int, int, int, int>> drawn;
  while (static_cast<int>(candidates.size()) < kCandidateTests) {
    const PatternPoint first = DrawPoint(engine);
    const PatternPoint second = DrawPoint(engine);
    if (first.x == second.x && first.y == second.y) {
      continue;
    }
    if (!drawn.insert({first.x, first.y, second.x, second.y}).second) {
      continue;
    }
    drawn.insert({second.x, second.y, first.x, first.y});
    candidates.push_back({static_cast<std::int8_t>(first.x), static_cast<std::int8_t>(first.y),
                          static_cast<std::int8_t>(second.x), static_cast<std::int8_t>(second.y)});
  }
  return candidates;
}

// Covariances of the model's Gaussian field, by squared distance (points of the disc are at most
// 2 r apart).
class FieldCovariance {
 public:
  FieldCovariance() : by_squared_distance_(4 * kBriefPatternRadius * kBriefPatternRadius + 1) {
    for (std::size_t d2 = 0; d2 < by_squared_distance_.size(); ++d2) {
      by_squared_distance_[d2] =
          std::exp(-static_cast<double>(d2) / (2.0 * kCorrelationLength * kCorrelationLength));
    }
  }
  double operator()(int ax, int ay, int bx, int by) const {
    return by_squared_distance_[static_cast<std::size_t>((ax - bx) * (ax - bx) +
                                                         (ay - by) * (ay - by))];
  }

 private:
  std::vector<double> by_squared_distance_;
};

std::array<BriefTest, kBriefTests> SelectDecorrelated(const std::vector<BriefTest>& candidates) {
  const FieldCovariance covariance;
  const int count = static_cast<int>(candidates.size());
  // Test i compares X_i = I(first) - I(second): its variance under the field, and how far its
  // bit's mean is from 1/2 given the ramp (an unbalanced bit carries less than one bit).
  std::vector<double> variance(count);
  std::vector<double> imbalance(count);
  for (int i = 0; i < count; ++i) {
    const BriefTest& t = candidates[i];
    variance[i] = 2.0 * (1.0 - covariance(t.first_x, t.first_y, t.second_x, t.second_y));
    const double mean_difference = kOrientationRamp * (t.first_x - t.second_x);
    imbalance[i] = std::abs(std::erf(mean_difference / std::sqrt(2.0 * variance[i])));
  }
  // For zero-mean jointly Gaussian differences with correlation rho, the signs correlate by
  // (2 / pi) asin(rho).
  auto bit_correlation = [&](int i, int j) {
    const BriefTest& a = candidates[i];
    const BriefTest& b = candidates[j];
    const double cross = covariance(a.first_x, a.first_y, b.first_x, b.first_y) -
                         covariance(a.first_x, a.first_y, b.second_x, b.second_y) -
                         covariance(a.second_x, a.second_y, b.first_x, b.first_y) +
                         covariance(a.second_x, a.second_y, b.second_x, b.second_y);
    const double rho = std::clamp(cross / std::sqrt(variance[i] * variance[j]), -1.0, 1.0);
    return std::abs(2.0 / kPi * std::asin(rho));
  };
  // ORB's greedy selection (Rublee et al. 2011), on the model instead of training patches: the
  // most balanced tests first, each kept only if nearly uncorrelated with those already kept.
  std::vector<int> order(count);
  for (int i = 0; i < count; ++i) {
    order[i] = i;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return imbalance[a] < imbalance[b]; });
  std::vector<int> kept;
  for (double threshold = kFirstCorrelationThreshold; kept.size() < kBriefTests;
       threshold += kCorrelationThresholdStep) {
    kept.clear();
    for (const int candidate : order) {
      const bool independent = std::all_of(kept.begin(), kept.end(), [&](int other) {
        return bit_correlation(candidate, other) <= threshold;
      });
      if (independent) {
        kept.push_back(candidate);
        if (kept.size() == kBriefTests) {
          break;
        }
      }
    }
  }
  std::array<BriefTest, kBriefTests> pattern{};
  for (int i = 0; i < kBriefTests; ++i) {
    pattern[i] = candidates[kept[i]];
  }
  return pattern;
}

}  // namespace

const std::array<BriefTest, kBriefTests>& BriefPattern() {
  static const std::array<BriefTest, kBriefTests> pattern = SelectDecorrelated(DrawCandidates());
  return pattern;
}

}  // namespace rgbds::features

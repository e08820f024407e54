#include "rgbds/slam/optim/rigid_registration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/SVD>

#include "rgbds/core/error.h"

namespace rgbds::slam {
namespace {

// A set is degenerate when the second singular value of its cross-covariance is below this
// fraction of the first: collinear (or coincident) points leave the rotation about their line
// free. For a thin triangle the ratio is about (height / length)^2, so this rejects heights
// under 1e-5 of the length.
constexpr double kRankTolerance = 1e-10;

// The least-squares rigid fit a_i ~ R b_i + t over `indices` (Umeyama without scale): the
// rotation from the SVD of the cross-covariance, with the reflection fix.
template <typename Indices>
bool FitRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
              const Indices& indices, Pose* T_a_b) {
  const double count = static_cast<double>(indices.size());
  if (indices.size() < 3) return false;
  Eigen::Vector3d centroid_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d centroid_b = Eigen::Vector3d::Zero();
  for (const int i : indices) {
    centroid_a += a[i];
    centroid_b += b[i];
  }
  centroid_a /= count;
  centroid_b /= count;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const int i : indices) {
    covariance += (a[i] - centroid_a) * (b[i] - centroid_b).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& singular_values = svd.singularValues();
  if (!(singular_values[0] > 0.0) || !std::isfinite(singular_values[0]) ||
      singular_values[1] <= kRankTolerance * singular_values[0]) {
    return false;
  }
  Eigen::Vector3d reflection_fix(1.0, 1.0, 1.0);
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) reflection_fix.z() = -1.0;
  const Eigen::Matrix3d rotation =
      svd.matrixU() * reflection_fix.asDiagonal() * svd.matrixV().transpose();
  *T_a_b = MakePose(rotation, centroid_a - rotation * centroid_b);
  return true;
}

// A uniform index in [0, n) from the generator's raw 64-bit output, by rejection (the low
// 2^64 mod n values would otherwise make small indices likelier). std::uniform_int_distribution
// is not used because its algorithm, and so its output, differs between standard libraries.
int UniformIndex(std::mt19937_64& random, int n) {
  const std::uint64_t range = static_cast<std::uint64_t>(n);
  const std::uint64_t threshold = (std::uint64_t{0} - range) % range;  // 2^64 mod n
  for (;;) {
    const std::uint64_t value = random();
    if (value >= threshold) return static_cast<int>(value % range);
  }
}

// Three distinct indices in [0, n), n >= 3.
std::array<int, 3> DrawSample(std::mt19937_64& random, int n) {
  std::array<int, 3> sample;
  sample[0] = UniformIndex(random, n);
  do {
    sample[1] = UniformIndex(random, n);
  } while (sample[1] == sample[0]);
  do {
    sample[2] = UniformIndex(random, n);
  } while (sample[2] == sample[0] || sample[2] == sample[1]);
  return sample;
}

// Samples drawn until, with `probability`, one of them was all inliers, when a fraction
// `inlier_ratio` of the pairs are: log(1 - p) / log(1 - w^3).
int RequiredIterations(double inlier_ratio, double probability, int max_iterations) {
  const double all_inliers = inlier_ratio * inlier_ratio * inlier_ratio;
  if (all_inliers >= 1.0) return 1;
  const double required = std::log1p(-probability) / std::log1p(-all_inliers);
  if (!(required < static_cast<double>(max_iterations))) return max_iterations;
  return std::max(1, static_cast<int>(std::ceil(required)));
}

// The pairs within their bound of T_a_b, and the sum of their squared normalised errors (to
// break ties between consensus sets of the same size).
struct Consensus {
  std::vector<int> inliers;
  double normalised_error = 0.0;

  bool BetterThan(const Consensus& other) const {
    if (inliers.size() != other.inliers.size()) return inliers.size() > other.inliers.size();
    return normalised_error < other.normalised_error;
  }
};

void Classify(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
              const std::vector<double>& max_error_squared, const Pose& T_a_b,
              Consensus* consensus) {
  consensus->inliers.clear();
  consensus->normalised_error = 0.0;
  const Eigen::Matrix3d rotation = T_a_b.linear();
  const Eigen::Vector3d translation = T_a_b.translation();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double error_squared = (a[i] - rotation * b[i] - translation).squaredNorm();
    if (error_squared <= max_error_squared[i]) {
      consensus->inliers.push_back(static_cast<int>(i));
      consensus->normalised_error += error_squared / max_error_squared[i];
    }
  }
}

// A rigid motion preserves distances: when i and j are both inliers of some T_a_b,
// | |a_i - a_j| - |b_i - b_j| | <= max_error_i + max_error_j. A sample that breaks this for a
// pair of its points cannot be all inliers, and is dropped before fitting.
bool DistancesAgree(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                    const std::vector<double>& max_error, int i, int j) {
  const double difference = std::abs((a[i] - a[j]).norm() - (b[i] - b[j]).norm());
  return difference <= max_error[i] + max_error[j];
}

void CheckPairs(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                const char* caller) {
  RGBDS_CHECK(a.size() == b.size(), "{}: {} points in a and {} in b, expected as many", caller,
              a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    RGBDS_CHECK(a[i].allFinite() && b[i].allFinite(),
                "{}: pair {} has a non-finite point: a ({}, {}, {}), b ({}, {}, {})", caller, i,
                a[i].x(), a[i].y(), a[i].z(), b[i].x(), b[i].y(), b[i].z());
  }
}

}  // namespace

bool AlignRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                Pose* T_a_b) {
  RGBDS_CHECK(T_a_b != nullptr, "rigid alignment: T_a_b must not be null");
  CheckPairs(a, b, "rigid alignment");
  std::vector<int> all(a.size());
  std::iota(all.begin(), all.end(), 0);
  return FitRigid(a, b, all, T_a_b);
}

void RigidRansacOptions::Check() const {
  RGBDS_CHECK(max_iterations >= 1, "rigid RANSAC: max_iterations is {}, expected at least 1",
              max_iterations);
  RGBDS_CHECK(min_inliers >= 3, "rigid RANSAC: min_inliers is {}, expected at least 3",
              min_inliers);
  RGBDS_CHECK(probability > 0.0 && probability < 1.0,
              "rigid RANSAC: probability is {}, expected in (0, 1)", probability);
  RGBDS_CHECK(refinement_rounds >= 0, "rigid RANSAC: refinement_rounds is {}, expected >= 0",
              refinement_rounds);
}

RigidRegistration RegisterRigidRansac(const std::vector<Eigen::Vector3d>& a,
                                      const std::vector<Eigen::Vector3d>& b,
                                      const std::vector<double>& max_error,
                                      const RigidRansacOptions& options) {
  options.Check();
  CheckPairs(a, b, "rigid RANSAC");
  RGBDS_CHECK(max_error.size() == a.size(), "rigid RANSAC: {} error bounds for {} pairs",
              max_error.size(), a.size());
  std::vector<double> max_error_squared(max_error.size());
  for (std::size_t i = 0; i < max_error.size(); ++i) {
    RGBDS_CHECK(std::isfinite(max_error[i]) && max_error[i] > 0.0,
                "rigid RANSAC: pair {} has max_error {}, expected finite and > 0", i, max_error[i]);
    max_error_squared[i] = max_error[i] * max_error[i];
  }

  const int num_pairs = static_cast<int>(a.size());
  RigidRegistration result;
  result.inliers.assign(a.size(), false);
  if (num_pairs < 3 || num_pairs < options.min_inliers) return result;

  std::mt19937_64 random(options.seed);
  Consensus best;
  Consensus candidate;
  Pose best_T_a_b = Pose::Identity();
  int required_iterations = options.max_iterations;
  int iteration = 0;
  for (; iteration < required_iterations; ++iteration) {
    const std::array<int, 3> sample = DrawSample(random, num_pairs);
    if (!DistancesAgree(a, b, max_error, sample[0], sample[1]) ||
        !DistancesAgree(a, b, max_error, sample[0], sample[2]) ||
        !DistancesAgree(a, b, max_error, sample[1], sample[2])) {
      continue;
    }
    Pose T_a_b;
    if (!FitRigid(a, b, sample, &T_a_b)) continue;
    Classify(a, b, max_error_squared, T_a_b, &candidate);
    if (!candidate.BetterThan(best)) continue;
    std::swap(best, candidate);
    best_T_a_b = T_a_b;
    required_iterations = RequiredIterations(static_cast<double>(best.inliers.size()) / num_pairs,
                                             options.probability, options.max_iterations);
  }
  result.iterations = iteration;
  if (best.inliers.size() < 3) return result;

  // Re-fit on the consensus and re-classify until the set is stable. A re-fit whose consensus is
  // smaller is not taken: the result never has fewer inliers than the best sample found.
  for (int round = 0; round < options.refinement_rounds; ++round) {
    Pose refined;
    if (!FitRigid(a, b, best.inliers, &refined)) break;
    Classify(a, b, max_error_squared, refined, &candidate);
    if (candidate.inliers.size() < best.inliers.size()) break;
    const bool stable = candidate.inliers == best.inliers;
    std::swap(best, candidate);
    best_T_a_b = refined;
    if (stable) break;
  }

  result.T_a_b = best_T_a_b;
  for (const int i : best.inliers) result.inliers[i] = true;
  result.inlier_count = static_cast<int>(best.inliers.size());
  result.found = result.inlier_count >= options.min_inliers;
  return result;
}

}  // namespace rgbds::slam

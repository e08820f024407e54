#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"

namespace rgbds::slam {

// The rigid transform (no scale) minimising sum |a_i - (R b_i + t)|^2 (Horn / Umeyama via SVD,
// with the reflection fix). Needs at least 3 non-collinear pairs; returns false otherwise (and
// leaves T_a_b alone). Throws rgbds::Error when a and b differ in size or a point is not finite.
bool AlignRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                Pose* T_a_b);

struct RigidRansacOptions {
  int max_iterations = 300;  // minimal 3-point samples drawn at most (degenerate ones count)
  int min_inliers = 20;      // fewer: no registration (at least 3)
  // Stop early once, with this probability, some sample was all inliers, given the inlier ratio
  // of the best consensus so far: log(1 - p) / log(1 - w^3) samples. In (0, 1).
  double probability = 0.99;
  int refinement_rounds = 5;  // re-fit on the inliers and re-classify, until stable (0: none)
  std::uint64_t seed = 1;
  void Check() const;  // throws rgbds::Error naming the field out of range
};

struct RigidRegistration {
  bool found = false;  // inlier_count >= min_inliers
  // The best consensus, also when not found (for diagnostics; identity and no inlier when no
  // sample could be fitted).
  Pose T_a_b = Pose::Identity();
  std::vector<bool> inliers;  // per pair: |a_i - T_a_b b_i| <= max_error[i]
  int inlier_count = 0;
  int iterations = 0;  // samples drawn
};

// 3D-3D RANSAC for RGB-D loop verification: pairs (a_i, b_i) of matched points in two frames,
// pair i an inlier when |a_i - T_a_b b_i| <= max_error[i] (callers give depth-dependent bounds:
// RGB-D depth noise grows with distance). Minimal samples of 3 pairs (skipped: those whose
// pairwise distances differ by more than the bounds allow, before fitting; collinear ones);
// the largest consensus wins, ties going to the smaller sum of (error / bound)^2. It is then
// refined by AlignRigid on its inliers and re-classified, up to refinement_rounds times, until
// the inlier set is stable; a re-fit with fewer inliers is not taken. With fewer than 3 or than
// min_inliers pairs it returns at once. Deterministic for a given seed, across standard
// libraries. Throws rgbds::Error when the three vectors differ in size, a point is not finite,
// a bound is not positive and finite, or for bad options.
RigidRegistration RegisterRigidRansac(const std::vector<Eigen::Vector3d>& a,
                                      const std::vector<Eigen::Vector3d>& b,
                                      const std::vector<double>& max_error,
                                      const RigidRansacOptions& options = {});

}  // namespace rgbds::slam

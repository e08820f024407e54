#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"

namespace rgbds::slam {

// The rigid transform (no scale) minimising sum |a_i - (R b_i + t)|^2 (Horn / Umeyama via SVD,
// with the reflection fix). Needs at least 3 non-collinear pairs; returns false otherwise.
bool AlignRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                Pose* T_a_b);

struct RigidRansacOptions {
  int max_iterations = 300;  // minimal 3-point samples drawn at most
  int min_inliers = 20;      // fewer: no registration
  double probability = 0.99;  // stop early once a model this likely found the best consensus
  int refinement_rounds = 5;  // re-fit on the inliers and re-classify, until stable
  std::uint64_t seed = 1;
  void Check() const;  // throws rgbds::Error naming the field out of range
};

struct RigidRegistration {
  bool found = false;
  Pose T_a_b = Pose::Identity();
  std::vector<bool> inliers;  // per pair
  int inlier_count = 0;
  int iterations = 0;
};

// 3D-3D RANSAC for RGB-D loop verification: pairs (a_i, b_i) of matched points in two frames,
// pair i an inlier when |a_i - T_a_b b_i| <= max_error[i] (callers give depth-dependent bounds:
// RGB-D depth noise grows with distance). Minimal samples of 3 pairs, the best consensus is
// refined by AlignRigid on its inliers. Deterministic for a given seed. Throws rgbds::Error when
// the three vectors differ in size or a bound is not positive.
RigidRegistration RegisterRigidRansac(const std::vector<Eigen::Vector3d>& a,
                                      const std::vector<Eigen::Vector3d>& b,
                                      const std::vector<double>& max_error,
                                      const RigidRansacOptions& options = {});

}  // namespace rgbds::slam

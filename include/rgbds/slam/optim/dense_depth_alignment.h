#pragma once

#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"

namespace rgbds::slam {

// The dense depth term of the frame pose: projective point-to-plane ICP of the current frame's
// depth against a reference keyframe's depth, on a subsampled level of both (160x120 for 640x480
// at level 2), in the undistorted pinhole camera the features use. OptimizePose adds it to the
// reprojection residuals in one problem: each round re-associates the frame's points with the
// reference at the pose reached so far.
//
// Why point-to-plane against the keyframe and not the last frame: the keyframe's depth does not
// move while the camera is near it, so the error does not add up from frame to frame, and local
// BA refines the keyframe's pose with its neighbours.

// Axial depth noise of a structured-light or time-of-flight camera, sigma(z) = constant +
// quadratic * (z - offset)^2 metres: Nguyen, Izadi and Lovell (3DIMPVT 2012) measured
// 0.0012 + 0.0019 (z - 0.4)^2 for the Kinect v1 between 0.5 and 3 m.
struct DepthNoiseModel {
  double constant = 0.0012;
  double quadratic = 0.0019;
  double offset = 0.4;
  double Sigma(double depth) const {
    const double d = depth - offset;
    return constant + quadratic * d * d;
  }
  void Check() const;
};

// One subsampled level of a depth image in an undistorted pinhole camera: points in the camera
// frame (z = 0: no depth there) and, for a reference, their unit normals (zero where the
// neighbourhood gives none).
struct DenseDepthLevel {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // the level's intrinsics
  std::vector<Eigen::Vector3f> points;            // row-major, width * height
  std::vector<Eigen::Vector3f> normals;           // empty for a frame used only as the source
  bool HasPoint(int index) const { return points[static_cast<std::size_t>(index)].z() > 0.0f; }
};

struct DenseDepthOptions {
  // Tracking.denseDepth: add the term to the local-map pose optimisation.
  bool enabled = false;
  // Tracking.denseLevel: the depth images are subsampled by 2^level (block averages).
  int level = 2;
  // Source points are taken every `source_stride` pixels of the level in both directions (the
  // reference is looked up at every pixel): 2 at level 2 is 80x60 points for 640x480.
  int source_stride = 2;
  // Tracking.denseWeight: multiplies the term's information (1 / sigma^2 of the noise model).
  double weight = 1.0;
  // Association gate: a frame point farther than this from its reference point (metres) is
  // left out of the round; the Huber threshold of the whitened point-to-plane residual.
  double max_distance = 0.05;
  double huber = 2.0;
  // Rounds need this many associated points for the term to be used at all.
  int min_correspondences = 100;
  DepthNoiseModel noise;
  void Check() const;
};

// What OptimizePose needs: the source points (the current frame's level, in its camera frame),
// the reference level with normals and the reference's pose.
struct DenseDepthTerm {
  const DenseDepthLevel* source = nullptr;
  const DenseDepthLevel* reference = nullptr;
  Pose T_reference_world = Pose::Identity();
  DenseDepthOptions options;
};

// One associated point: the source point in its camera frame, the reference plane in the world
// (n_world . x = offset) and the residual's weight (sqrt of information times the robust weight).
struct DenseCorrespondence {
  Eigen::Vector3d p_cam = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  double offset = 0.0;
  double sqrt_weight = 1.0;
};

// Associates the source points with the reference at T_cam_world (projective: each point goes
// to the reference pixel it projects to); points off the reference image, without a reference
// normal or beyond the distance gate are left out. Robust weights are Huber's at this pose.
std::vector<DenseCorrespondence> AssociateDense(const DenseDepthTerm& term,
                                                const Pose& T_cam_world);

// The whitened point-to-plane residual of one correspondence at T_cam_world.
double DenseResidual(const DenseCorrespondence& correspondence, const Pose& T_cam_world);

}  // namespace rgbds::slam

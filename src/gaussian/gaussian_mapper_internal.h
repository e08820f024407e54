#pragma once

// Private to GaussianMapper's sources (gaussian_mapper*.cc): helpers more than one of them uses.

#include <cmath>
#include <cstdint>
#include <vector>

#include "rgbds/core/error.h"
#include "rgbds/core/pose.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::mapper_internal {

inline float Logit(float p) { return std::log(p / (1.0f - p)); }

// Keyframe poses must be rigid to 1e-3 (they come from the SLAM back-end, whose poses are
// re-normalised after every optimisation); the error names the keyframe and how far off it is.
inline void CheckKeyframePose(const Pose& T_world_cam, const char* which, std::uint32_t id) {
  const double error = RigidTransformError(T_world_cam.matrix());
  RGBDS_CHECK(
      error <= 1e-3,
      "Gaussian mapper: {} of keyframe {} is not a finite rigid transform (deviation {:.3g}, "
      "expected <= 1e-3; translation {:.6g} {:.6g} {:.6g})",
      which, id, error, T_world_cam.translation().x(), T_world_cam.translation().y(),
      T_world_cam.translation().z());
}

// The densification statistics of one training view (GaussianMapper::AccumulateDensifyStatistics;
// the CUDA back-end's kernel is tested against this function): every row of `gradients` (the
// listed ones, or all with all_rows) that composited in the view (a non-zero opacity gradient)
// adds its view-space gradient norm in 3DGS's units to `gradient_sum`, one to `visible_count`
// and stamps `last_visible` with `iteration`. `threads`: OpenMP threads (0: OpenMP's default).
void AccumulateViewSpaceGradients(const GaussianModel& model, const GaussianGradients& gradients,
                                  const RenderView& view, long long iteration, int threads,
                                  std::vector<float>* gradient_sum,
                                  std::vector<std::uint32_t>* visible_count,
                                  std::vector<long long>* last_visible);

}  // namespace rgbds::mapper_internal

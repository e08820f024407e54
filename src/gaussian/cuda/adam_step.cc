#include "cuda/adam_step.h"

#include <cmath>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_model.h"

namespace rgbds::cuda {

DeviceAdamStep MakeDeviceAdamStep(const AdamOptions& options, long long next_step,
                                  const bool skip[kAdamSlotCount]) {
  RGBDS_CHECK(next_step >= 1,
              "device Adam step {} requested, expected 1 or more (the step count "
              "after the step)",
              next_step);
  // An optimiser without Gaussians at the completed step count gives the rates through the CPU's
  // own LearningRate (and checks the options as the CPU does).
  AdamOptimizer rates(options, GaussianModel());
  rates.Restore(next_step - 1, {}, {});
  constexpr AdamGroup kSlotGroups[kAdamSlotCount] = {
      AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kLogRadius,
      AdamGroup::kOpacity,  AdamGroup::kShDc,     AdamGroup::kShRest,   AdamGroup::kSemantic};

  // AdamOptimizer::Step's derivation, expression for expression.
  const double t = static_cast<double>(next_step);
  const double bias_correction1 = 1.0 - std::pow(options.beta1, t);
  const double bias_correction2 = 1.0 - std::pow(options.beta2, t);
  DeviceAdamStep step;
  for (int s = 0; s < kAdamSlotCount; ++s) {
    step.step_size[s] = static_cast<float>(rates.LearningRate(kSlotGroups[s]) / bias_correction1);
    step.skip[s] = skip[s];
  }
  step.beta1 = static_cast<float>(options.beta1);
  step.beta2 = static_cast<float>(options.beta2);
  step.one_minus_beta1 = static_cast<float>(1.0 - options.beta1);
  step.one_minus_beta2 = static_cast<float>(1.0 - options.beta2);
  step.inverse_sqrt_bias_correction2 = static_cast<float>(1.0 / std::sqrt(bias_correction2));
  step.epsilon = static_cast<float>(options.epsilon);
  return step;
}

DensifyView MakeDensifyView(const RenderView& view) {
  const Eigen::Matrix3f rotation = view.T_cam_world.linear().cast<float>();
  const Eigen::Vector3f translation = view.T_cam_world.translation().cast<float>();
  DensifyView densify;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) densify.rotation[3 * r + c] = rotation(r, c);
    densify.translation[r] = translation[r];
  }
  densify.half_width = 0.5f * static_cast<float>(view.camera.width());
  densify.half_height = 0.5f * static_cast<float>(view.camera.height());
  densify.inverse_fx = 1.0f / static_cast<float>(view.camera.fx());
  densify.inverse_fy = 1.0f / static_cast<float>(view.camera.fy());
  return densify;
}

}  // namespace rgbds::cuda

// GaussianMapper: what a saved map keeps and restores (keyframe states, training state, model) (the
// rest of the class is in gaussian_mapper.cc).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <utility>

#include "gaussian_mapper_internal.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {

using mapper_internal::CheckKeyframePose;
using mapper_internal::Logit;

const Exposure& GaussianMapper::KeyframeExposure(std::uint32_t id) const {
  return FindKeyframe(id).exposure;
}

void GaussianMapper::ApplyExposure(std::uint32_t id, RenderOutput* output) const {
  RGBDS_CHECK(output != nullptr, "Gaussian mapper: ApplyExposure without an output");
  FindKeyframe(id).exposure.Apply(&output->rgb);
}

std::optional<std::uint32_t> GaussianMapper::NearestKeyframe(
    const std::vector<std::pair<std::uint32_t, std::size_t>>& keyframe_frames, std::size_t frame) {
  std::optional<std::uint32_t> best;
  std::size_t best_frame = 0, best_distance = 0;
  for (const auto& [id, keyframe_frame] : keyframe_frames) {
    const std::size_t distance =
        keyframe_frame > frame ? keyframe_frame - frame : frame - keyframe_frame;
    if (!best || distance < best_distance ||
        (distance == best_distance && keyframe_frame < best_frame)) {
      best = id;
      best_frame = keyframe_frame;
      best_distance = distance;
    }
  }
  return best;
}

void GaussianMapper::ApplyNearestExposure(
    const std::vector<std::pair<std::uint32_t, std::size_t>>& keyframe_frames, std::size_t frame,
    RenderOutput* output) const {
  if (options_.exposure.mode == ExposureMode::kOff) return;
  if (const auto nearest = NearestKeyframe(keyframe_frames, frame)) ApplyExposure(*nearest, output);
}

std::vector<GaussianKeyframeState> GaussianMapper::KeyframeStates() const {
  std::vector<GaussianKeyframeState> states;
  states.reserve(keyframes_.size());
  for (const Keyframe& keyframe : keyframes_) {
    states.push_back({keyframe.id, keyframe.T_world_cam, keyframe.uses, keyframe.last_used,
                      keyframe.added_at, keyframe.exposure});
  }
  return states;
}

namespace {

// AdamOptimizer's slots as (group, array) pairs, in its order.
constexpr std::pair<AdamGroup, int> kAdamSlots[8] = {
    {AdamGroup::kPosition, 0},  {AdamGroup::kPosition, 1}, {AdamGroup::kPosition, 2},
    {AdamGroup::kLogRadius, 0}, {AdamGroup::kOpacity, 0},  {AdamGroup::kShDc, 0},
    {AdamGroup::kShRest, 0},    {AdamGroup::kSemantic, 0}};

}  // namespace

GaussianTrainingState GaussianMapper::TrainingState() const {
  SyncToHost();
  GaussianTrainingState state;
  state.iterations = iterations_;
  state.gradient_sum = gradient_sum_;
  state.visible_count = visible_count_;
  state.last_visible = last_visible_;
  state.contribution_max = contribution_max_;
  state.contribution_views = contribution_views_;
  std::ostringstream random;
  random << random_;
  state.random_state = random.str();
  state.seeded = counters_.seeded;
  state.cloned = counters_.cloned;
  state.split = counters_.split;
  state.pruned = counters_.pruned;
  state.pruned_contribution = counters_.pruned_contribution;
  state.optimizer_step = optimizer_.step();
  state.moment_step = optimizer_.moment_steps();
  for (std::size_t s = 0; s < state.first_moment.size(); ++s) {
    state.first_moment[s] = optimizer_.first_moment(kAdamSlots[s].first, kAdamSlots[s].second);
    state.second_moment[s] = optimizer_.second_moment(kAdamSlots[s].first, kAdamSlots[s].second);
  }
  return state;
}

void GaussianMapper::RestoreKeyframe(const GaussianKeyframeState& state,
                                     const ImagePyramidInput& images) {
  RGBDS_CHECK(!HasKeyframe(state.id), "Gaussian mapper: keyframe id {} was already added",
              state.id);
  CheckKeyframePose(state.T_world_cam, "restored pose", state.id);
  Keyframe keyframe;
  keyframe.id = state.id;
  keyframe.T_world_cam = state.T_world_cam;
  BuildPyramid(keyframe, images);
  keyframe.uses = state.uses;
  keyframe.last_used = state.last_used;
  keyframe.added_at = state.added_at;
  keyframe.exposure = state.exposure;
  keyframes_.push_back(std::move(keyframe));
  keyframe_index_[state.id] = keyframes_.size() - 1;
  ReleaseImagesOverBudget(&keyframes_.back());
}

void GaussianMapper::RestoreModel(const GaussianModel& model, const GaussianTrainingState* state) {
  RGBDS_CHECK(model.sh_degree() == options_.sh_degree,
              "Gaussian mapper: the restored model has SH degree {}, the mapper's options {}",
              model.sh_degree(), options_.sh_degree);
  const std::size_t n = model.size();
  RGBDS_CHECK(n <= options_.densify.max_gaussians,
              "Gaussian mapper: the restored model holds {} Gaussians, over the budget of {} "
              "(densify.max_gaussians)",
              n, options_.densify.max_gaussians);
  const std::size_t rest = 3 * static_cast<std::size_t>(model.sh_coefficients() - 1);
  RGBDS_CHECK(model.position_x.size() == n && model.position_y.size() == n &&
                  model.position_z.size() == n && model.opacity_logit.size() == n &&
                  model.sh_dc.size() == 3 * n && model.sh_rest.size() == rest * n &&
                  model.semantic.size() == 3 * n && model.anchor_keyframe.size() == n,
              "Gaussian mapper: the restored model's arrays disagree in size ({} Gaussians)", n);
  SyncToHost();  // the statistics' sizes must follow the model's on both sides
  ChangedOnHost();
  std::mt19937_64 random = random_;
  if (state != nullptr) {
    RGBDS_CHECK(state->gradient_sum.size() == n && state->visible_count.size() == n &&
                    state->last_visible.size() == n,
                "Gaussian mapper: the restored training state has {}, {} and {} statistics rows "
                "for {} Gaussians",
                state->gradient_sum.size(), state->visible_count.size(), state->last_visible.size(),
                n);
    RGBDS_CHECK((state->contribution_max.empty() && state->contribution_views.empty()) ||
                    (state->contribution_max.size() == n && state->contribution_views.size() == n),
                "Gaussian mapper: the restored training state has {} and {} contribution rows "
                "for {} Gaussians",
                state->contribution_max.size(), state->contribution_views.size(), n);
    std::istringstream text(state->random_state);
    text >> random;
    RGBDS_CHECK(!text.fail(), "Gaussian mapper: the restored sampler state does not parse");
  }

  GaussianModel restored(model.sh_degree(), model_.max_size());
  restored.Reserve(n);
  restored.Append(n);
  restored.position_x = model.position_x;
  restored.position_y = model.position_y;
  restored.position_z = model.position_z;
  restored.log_radius = model.log_radius;
  restored.opacity_logit = model.opacity_logit;
  restored.sh_dc = model.sh_dc;
  restored.sh_rest = model.sh_rest;
  restored.semantic = model.semantic;
  restored.anchor_keyframe = model.anchor_keyframe;
  model_ = std::move(restored);
  culler_stale_ = true;
  optimizer_ = AdamOptimizer(options_.adam, model_);
  if (state != nullptr) {
    optimizer_.Restore(state->optimizer_step, state->first_moment, state->second_moment,
                       state->moment_step);
    iterations_ = state->iterations;
    gradient_sum_ = state->gradient_sum;
    visible_count_ = state->visible_count;
    last_visible_ = state->last_visible;
    contribution_max_ = state->contribution_max;
    contribution_views_ = state->contribution_views;
    contribution_max_.resize(n, 0.0f);  // older maps: no view counted yet
    contribution_views_.resize(n, 0u);
    random_ = random;
    counters_.seeded = state->seeded;
    counters_.cloned = state->cloned;
    counters_.split = state->split;
    counters_.pruned = state->pruned;
    counters_.pruned_contribution = state->pruned_contribution;
  } else {
    gradient_sum_.assign(n, 0.0f);
    visible_count_.assign(n, 0u);
    last_visible_.assign(n, iterations_);
    contribution_max_.assign(n, 0.0f);
    contribution_views_.assign(n, 0u);
  }
}

}  // namespace rgbds

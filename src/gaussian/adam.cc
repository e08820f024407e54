#include "rgbds/gaussian/adam.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

constexpr const char* kSlotNames[] = {"position_x",    "position_y", "position_z", "log_radius",
                                      "opacity_logit", "sh_dc",      "sh_rest",    "semantic"};

// GaussianModel or const GaussianModel.
template <typename Model>
auto& ModelArray(Model& model, int slot) {
  switch (slot) {
    case 0:
      return model.position_x;
    case 1:
      return model.position_y;
    case 2:
      return model.position_z;
    case 3:
      return model.log_radius;
    case 4:
      return model.opacity_logit;
    case 5:
      return model.sh_dc;
    case 6:
      return model.sh_rest;
    default:
      return model.semantic;
  }
}

const std::vector<float>& GradientArray(const GaussianGradients& gradients, int slot) {
  switch (slot) {
    case 0:
      return gradients.position_x;
    case 1:
      return gradients.position_y;
    case 2:
      return gradients.position_z;
    case 3:
      return gradients.log_radius;
    case 4:
      return gradients.opacity_logit;
    case 5:
      return gradients.sh_dc;
    case 6:
      return gradients.sh_rest;
    default:
      return gradients.semantic;
  }
}

// First slot of each group (position has three, x y z).
constexpr int kFirstSlot[kAdamGroupCount] = {0, 3, 4, 5, 6, 7};

// What one step applies to every value: Step() and StepRows() share it, so that a value stepped
// by either is updated bit for bit alike.
struct StepConstants {
  float beta1, beta2, one_minus_beta1, one_minus_beta2, inv_sqrt_bias_correction2, epsilon;
};

inline void UpdateValue(float g, float step_size, const StepConstants& k, float* __restrict p,
                        float* __restrict m, float* __restrict v) {
  *m = k.beta1 * *m + k.one_minus_beta1 * g;
  *v = k.beta2 * *v + k.one_minus_beta2 * g * g;
  *p -= step_size * *m / (std::sqrt(*v) * k.inv_sqrt_bias_correction2 + k.epsilon);
}

}  // namespace

double ExponentialLrSchedule::operator()(long long step) const {
  const double t = std::clamp(static_cast<double>(step) / max_steps, 0.0, 1.0);
  // Interpolating the logarithms keeps the endpoints exact and every rate positive.
  return std::exp((1.0 - t) * std::log(lr_init) + t * std::log(lr_final));
}

void ExponentialLrSchedule::Check() const {
  RGBDS_CHECK(std::isfinite(lr_init) && lr_init > 0.0,
              "ExponentialLrSchedule.lr_init is {}, expected a finite rate > 0", lr_init);
  RGBDS_CHECK(std::isfinite(lr_final) && lr_final > 0.0,
              "ExponentialLrSchedule.lr_final is {}, expected a finite rate > 0", lr_final);
  RGBDS_CHECK(max_steps > 0, "ExponentialLrSchedule.max_steps is {}, expected > 0", max_steps);
}

void AdamOptions::Check() const {
  position.Check();
  RGBDS_CHECK(std::isfinite(scene_extent) && scene_extent > 0.0,
              "AdamOptions.scene_extent is {}, expected a finite extent > 0 (metres)",
              scene_extent);
  const std::pair<const char*, double> rates[] = {{"log_radius_lr", log_radius_lr},
                                                  {"opacity_lr", opacity_lr},
                                                  {"sh_dc_lr", sh_dc_lr},
                                                  {"sh_rest_lr", sh_rest_lr},
                                                  {"semantic_lr", semantic_lr}};
  for (const auto& [name, rate] : rates) {
    RGBDS_CHECK(std::isfinite(rate) && rate >= 0.0,
                "AdamOptions.{} is {}, expected a finite rate >= 0 (0 freezes the group)", name,
                rate);
  }
  RGBDS_CHECK(beta1 >= 0.0 && beta1 < 1.0, "AdamOptions.beta1 is {}, expected [0, 1)", beta1);
  RGBDS_CHECK(beta2 >= 0.0 && beta2 < 1.0, "AdamOptions.beta2 is {}, expected [0, 1)", beta2);
  RGBDS_CHECK(std::isfinite(epsilon) && epsilon > 0.0,
              "AdamOptions.epsilon is {}, expected a finite value > 0", epsilon);
  RGBDS_CHECK(threads >= 0, "AdamOptions.threads is {}, expected 0 (OpenMP's default) or more",
              threads);
}

AdamOptimizer::AdamOptimizer(const AdamOptions& options, const GaussianModel& model)
    : options_(options), size_(model.size()) {
  options_.Check();
  const std::size_t rest = static_cast<std::size_t>(model.sh_coefficients() - 1);
  const AdamGroup groups[kSlotCount] = {
      AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kLogRadius,
      AdamGroup::kOpacity,  AdamGroup::kShDc,     AdamGroup::kShRest,   AdamGroup::kSemantic};
  const std::size_t strides[kSlotCount] = {1, 1, 1, 1, 1, 3, 3 * rest, 3};
  for (int s = 0; s < kSlotCount; ++s) {
    slots_[s].group = groups[s];
    slots_[s].stride = strides[s];
    slots_[s].first.assign(size_ * strides[s], 0.0f);
    slots_[s].second.assign(size_ * strides[s], 0.0f);
  }
  moment_step_.assign(size_, 0);
}

double AdamOptimizer::LearningRate(AdamGroup group) const {
  switch (group) {
    case AdamGroup::kPosition:
      return options_.scene_extent * options_.position(step_);
    case AdamGroup::kLogRadius:
      return options_.log_radius_lr;
    case AdamGroup::kOpacity:
      return options_.opacity_lr;
    case AdamGroup::kShDc:
      return options_.sh_dc_lr;
    case AdamGroup::kShRest:
      return options_.sh_rest_lr;
    case AdamGroup::kSemantic:
      return options_.semantic_lr;
  }
  return 0.0;
}

void AdamOptimizer::CheckStep(const GaussianModel& model,
                              const GaussianGradients& gradients) const {
  RGBDS_CHECK(model.size() == size_,
              "Adam holds moments for {} Gaussians, the model has {} (call Append/Compact with "
              "the model's)",
              size_, model.size());
  for (int s = 0; s < kSlotCount; ++s) {
    const std::size_t expected = size_ * slots_[s].stride;
    RGBDS_CHECK(ModelArray(model, s).size() == expected,
                "Adam: model array {} has {} values, expected {}", kSlotNames[s],
                ModelArray(model, s).size(), expected);
    const std::size_t gradient_size = GradientArray(gradients, s).size();
    RGBDS_CHECK(gradient_size == expected || gradient_size == 0,
                "Adam: gradient array {} has {} values, expected {} (or 0 to skip the group)",
                kSlotNames[s], gradient_size, expected);
  }
}

void AdamOptimizer::CatchUp(std::size_t row) {
  const long long skipped = step_ - moment_step_[row];
  if (skipped <= 0) return;
  const float decay1 = static_cast<float>(std::pow(options_.beta1, static_cast<double>(skipped)));
  const float decay2 = static_cast<float>(std::pow(options_.beta2, static_cast<double>(skipped)));
  for (Slot& slot : slots_) {
    float* first = slot.first.data() + row * slot.stride;
    float* second = slot.second.data() + row * slot.stride;
    for (std::size_t e = 0; e < slot.stride; ++e) {
      first[e] *= decay1;
      second[e] *= decay2;
    }
  }
  moment_step_[row] = step_;
}

namespace {

// The constants of the step that makes `step` completed steps, and the rates it uses.
StepConstants MakeConstants(const AdamOptions& options, long long step, double* bias_correction1) {
  const double t = static_cast<double>(step);
  *bias_correction1 = 1.0 - std::pow(options.beta1, t);
  const double bias_correction2 = 1.0 - std::pow(options.beta2, t);
  // 1 - beta in double then rounded (not 1 - float(beta)), so that the first bias-corrected
  // step is lr sign(g) to float precision.
  StepConstants k;
  k.beta1 = static_cast<float>(options.beta1);
  k.beta2 = static_cast<float>(options.beta2);
  k.one_minus_beta1 = static_cast<float>(1.0 - options.beta1);
  k.one_minus_beta2 = static_cast<float>(1.0 - options.beta2);
  k.inv_sqrt_bias_correction2 = static_cast<float>(1.0 / std::sqrt(bias_correction2));
  k.epsilon = static_cast<float>(options.epsilon);
  return k;
}

}  // namespace

void AdamOptimizer::Step(GaussianModel* model, const GaussianGradients& gradients) {
  CheckStep(*model, gradients);
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  if (lagging_) {
    // Rows that StepRows() left behind: their moments first get the decay they missed.
    const std::ptrdiff_t rows = static_cast<std::ptrdiff_t>(size_);
#pragma omp parallel for num_threads(team) schedule(static) if (rows > 16384)
    for (std::ptrdiff_t row = 0; row < rows; ++row) CatchUp(static_cast<std::size_t>(row));
    lagging_ = false;
  }

  // Rates use the step count before this step (the first step gets position(0) = lr_init).
  double rates[kAdamGroupCount];
  for (int g = 0; g < kAdamGroupCount; ++g) rates[g] = LearningRate(static_cast<AdamGroup>(g));
  ++step_;
  double bias_correction1 = 1.0;
  const StepConstants constants = MakeConstants(options_, step_, &bias_correction1);

  for (int s = 0; s < kSlotCount; ++s) {
    const std::vector<float>& gradient_array = GradientArray(gradients, s);
    if (gradient_array.empty()) continue;
    Slot& slot = slots_[s];
    const float step_size =
        static_cast<float>(rates[static_cast<int>(slot.group)] / bias_correction1);
    const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(gradient_array.size());
    float* __restrict parameter = ModelArray(*model, s).data();
    float* __restrict first = slot.first.data();
    float* __restrict second = slot.second.data();
    const float* __restrict gradient = gradient_array.data();
    // Below ~16 k values starting the team costs more than the update itself.
#pragma omp parallel for simd num_threads(team) schedule(static) if (count > 16384)
    for (std::ptrdiff_t i = 0; i < count; ++i) {
      UpdateValue(gradient[i], step_size, constants, &parameter[i], &first[i], &second[i]);
    }
  }
  std::fill(moment_step_.begin(), moment_step_.end(), step_);
}

void AdamOptimizer::StepRows(GaussianModel* model, const GaussianGradients& gradients,
                             const std::vector<std::uint32_t>& rows) {
  CheckStep(*model, gradients);
  RGBDS_CHECK(rows.empty() || rows.back() < size_,
              "Adam: row {} is outside the {} Gaussians it holds moments for",
              rows.empty() ? 0u : rows.back(), size_);
  double rates[kAdamGroupCount];
  for (int g = 0; g < kAdamGroupCount; ++g) rates[g] = LearningRate(static_cast<AdamGroup>(g));
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(rows.size());
  const long long previous_step = step_;
  double bias_correction1 = 1.0;
  const StepConstants constants = MakeConstants(options_, previous_step + 1, &bias_correction1);
  float step_sizes[kSlotCount];
  float* parameters[kSlotCount];
  const float* gradient_arrays[kSlotCount];
  for (int s = 0; s < kSlotCount; ++s) {
    step_sizes[s] = static_cast<float>(rates[static_cast<int>(slots_[s].group)] / bias_correction1);
    parameters[s] = ModelArray(*model, s).data();
    const std::vector<float>& gradient_array = GradientArray(gradients, s);
    gradient_arrays[s] = gradient_array.empty() ? nullptr : gradient_array.data();
  }
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
  // The rows come in runs of consecutive rows (the culler's chunks): each run is stepped like
  // Step() steps the whole model, one unit-stride vector loop per array. Each thread takes a
  // contiguous part of the list; a run cut by a part boundary is two runs.
  const int parts = count > 8192 ? team : 1;
#pragma omp parallel num_threads(parts)
  {
    const int part = omp_get_thread_num();
    const std::ptrdiff_t part_begin = count * part / parts, part_end = count * (part + 1) / parts;
    std::ptrdiff_t k = part_begin;
    while (k < part_end) {
      std::ptrdiff_t run_end = k + 1;
      while (run_end < part_end && rows[static_cast<std::size_t>(run_end)] ==
                                       rows[static_cast<std::size_t>(run_end - 1)] + 1) {
        ++run_end;
      }
      const std::size_t first_row = rows[static_cast<std::size_t>(k)];
      const std::size_t end_row = first_row + static_cast<std::size_t>(run_end - k);
      for (std::size_t row = first_row; row < end_row; ++row) CatchUp(row);  // to previous_step
      for (int s = 0; s < kSlotCount; ++s) {
        if (gradient_arrays[s] == nullptr || slots_[s].stride == 0) continue;
        Slot& slot = slots_[s];
        const std::size_t begin = first_row * slot.stride, end = end_row * slot.stride;
        float* __restrict parameter = parameters[s];
        float* __restrict first = slot.first.data();
        float* __restrict second = slot.second.data();
        const float* __restrict gradient = gradient_arrays[s];
        const float step_size = step_sizes[s];
#pragma omp simd
        for (std::size_t e = begin; e < end; ++e) {
          UpdateValue(gradient[e], step_size, constants, &parameter[e], &first[e], &second[e]);
        }
      }
      for (std::size_t row = first_row; row < end_row; ++row) moment_step_[row] = previous_step + 1;
      k = run_end;
    }
  }
  step_ = previous_step + 1;
  if (rows.size() < size_) lagging_ = true;
}

void AdamOptimizer::Append(std::size_t count) {
  size_ += count;
  moment_step_.resize(size_, step_);  // zero moments are current at every step
  for (Slot& slot : slots_) {
    slot.first.resize(size_ * slot.stride, 0.0f);
    slot.second.resize(size_ * slot.stride, 0.0f);
  }
}

void AdamOptimizer::Compact(const std::vector<bool>& keep) {
  RGBDS_CHECK(keep.size() == size_, "Adam keep mask has {} entries, expected one per Gaussian ({})",
              keep.size(), size_);
  // Every moment array on its own (side by side: densify and prune on large maps).
  const int team = options_.threads > 0 ? options_.threads : omp_get_max_threads();
#pragma omp parallel for num_threads(team) schedule(dynamic, 1) if (size_ > 16384)
  for (int array = 0; array <= 2 * kSlotCount; ++array) {
    if (array == 2 * kSlotCount) {
      CompactRows(moment_step_, keep);
      continue;
    }
    Slot& slot = slots_[array / 2];
    if (slot.stride == 0) continue;
    CompactRows(array % 2 == 0 ? slot.first : slot.second, keep, slot.stride);
  }
  size_ = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), true));
}

void AdamOptimizer::ZeroMoments(AdamGroup group) {
  for (Slot& slot : slots_) {
    if (slot.group != group) continue;
    std::fill(slot.first.begin(), slot.first.end(), 0.0f);
    std::fill(slot.second.begin(), slot.second.end(), 0.0f);
  }
}

const AdamOptimizer::Slot& AdamOptimizer::SlotOf(AdamGroup group, int array) const {
  const int max_array = group == AdamGroup::kPosition ? 2 : 0;
  RGBDS_CHECK(array >= 0 && array <= max_array,
              "Adam moment array {} requested, the group has arrays 0 to {}", array, max_array);
  return slots_[kFirstSlot[static_cast<int>(group)] + array];
}

const std::vector<float>& AdamOptimizer::first_moment(AdamGroup group, int array) const {
  return SlotOf(group, array).first;
}

const std::vector<float>& AdamOptimizer::second_moment(AdamGroup group, int array) const {
  return SlotOf(group, array).second;
}

void AdamOptimizer::Restore(long long step, const std::array<std::vector<float>, 8>& first,
                            const std::array<std::vector<float>, 8>& second,
                            const std::vector<long long>& moment_steps) {
  RGBDS_CHECK(step >= 0, "Adam restore: step {} is negative, expected a completed-step count",
              step);
  for (int k = 0; k < kSlotCount; ++k) {
    const std::size_t expected = size_ * slots_[k].stride;
    RGBDS_CHECK(first[k].size() == expected && second[k].size() == expected,
                "Adam restore: moments of array {} hold {} and {} floats, expected {} ({} "
                "Gaussians x {})",
                k, first[k].size(), second[k].size(), expected, size_, slots_[k].stride);
  }
  RGBDS_CHECK(moment_steps.empty() || moment_steps.size() == size_,
              "Adam restore: {} moment steps for {} Gaussians, expected one per Gaussian (or "
              "none)",
              moment_steps.size(), size_);
  for (const long long moment_step : moment_steps) {
    RGBDS_CHECK(moment_step >= 0 && moment_step <= step,
                "Adam restore: a moment step is {}, expected 0 to the step count {}", moment_step,
                step);
  }
  step_ = step;
  for (int k = 0; k < kSlotCount; ++k) {
    slots_[k].first = first[k];
    slots_[k].second = second[k];
  }
  if (moment_steps.empty()) {
    moment_step_.assign(size_, step);
  } else {
    moment_step_ = moment_steps;
  }
  lagging_ = std::any_of(moment_step_.begin(), moment_step_.end(),
                         [step](long long s) { return s < step; });
}

}  // namespace rgbds

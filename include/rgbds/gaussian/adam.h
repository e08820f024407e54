#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// lr(t) = lr_init (lr_final / lr_init)^(t / max_steps), log-linear from lr_init at t = 0 to
// lr_final at t = max_steps and held at lr_final beyond (3DGS's get_expon_lr_func without its
// optional warm-up delay, which 3DGS leaves off by default).
struct ExponentialLrSchedule {
  double lr_init = 1.6e-4;   // rate at step 0
  double lr_final = 1.6e-6;  // rate at max_steps and after
  int max_steps = 30000;     // steps of the decay

  double operator()(long long step) const;
  void Check() const;  // throws rgbds::Error naming the field out of range
};

// The parameter groups of GaussianModel (and GaussianGradients), each with its own rate.
enum class AdamGroup { kPosition, kLogRadius, kOpacity, kShDc, kShRest, kSemantic };
inline constexpr int kAdamGroupCount = 6;

struct AdamOptions {
  // Position rate schedule in metres per step for a scene of extent 1 m; it is multiplied by
  // scene_extent (3DGS: 1.6e-4 -> 1.6e-6 over 30000 steps, times spatial_lr_scale).
  ExponentialLrSchedule position{};
  // Scene extent (metres) scaling the position rates, so the step size follows the scene's size.
  double scene_extent = 1.0;
  double log_radius_lr = 5e-3;  // 3DGS scaling_lr
  double opacity_lr = 5e-2;     // 3DGS opacity_lr (on the logit)
  double sh_dc_lr = 2.5e-3;     // 3DGS feature_lr
  double sh_rest_lr = 1.25e-4;  // 3DGS feature_lr / 20
  double semantic_lr = 2.5e-3;  // like the colour's DC term (same [0, 1] range)
  double beta1 = 0.9;           // first-moment decay
  double beta2 = 0.999;         // second-moment decay
  // Added to sqrt(v_hat). 3DGS uses 1e-15 (PyTorch's default is 1e-8): with tiny gradients the
  // step stays close to lr sign(g) instead of being damped.
  double epsilon = 1e-15;
  int threads = 0;  // OpenMP threads of the update (0 = OpenMP's default)

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// Adam (PyTorch's formulation, bias-corrected) over the arrays of a GaussianModel:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,
//   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
//
// Step count: one global t shared by every Gaussian, as 3DGS (it keeps the optimiser's step
// when densification concatenates new rows with zero moments). A Gaussian appended at step t
// therefore starts with zero moments but an almost finished bias correction, so its first steps
// are (1 - b1) g / sqrt((1 - b2) g^2) ~ 3.16 lr, not lr. The position rate at step t (t = 1 for
// the first Step) is scene_extent * position(t - 1).
//
// The moments follow the model: Append() and Compact() must be called with the model's
// Append()/Compact() so that row i of the moments is Gaussian i.
//
// Sparse steps (StepRows: only the rows a view saw, "selective Adam"). A row that is not stepped
// keeps its parameters: it gets none of the updates that the dense optimiser would make from its
// momentum alone while it is out of view. Its moments are decayed lazily instead: each row
// remembers the step that last brought its moments up to date, and when it is stepped again k
// steps later its moments are first multiplied by b1^k and b2^k, what k dense steps with a zero
// gradient would have left (up to float rounding of the powers). So the moments are always the
// dense optimiser's, and the bias correction (1 - b^t with the global t) and the position rate
// (scene_extent * position(t - 1), the global schedule) are exactly the dense ones: the rule
// differs from Step() only in the momentum-only updates of rows out of view. A row stepped at
// every step (k = 0) is updated bit for bit as by Step(); Step() itself first catches up rows
// that skipped steps.
class AdamOptimizer {
 public:
  // Zero moments for the model's current Gaussians; sh_rest's stride comes from its SH degree.
  AdamOptimizer(const AdamOptions& options, const GaussianModel& model);

  const AdamOptions& options() const { return options_; }
  std::size_t size() const { return size_; }
  long long step() const { return step_; }  // completed steps

  // Rate of `group` for the next Step().
  double LearningRate(AdamGroup group) const;

  // One step over every group: updates the moments and the model's parameters in place.
  // Gradient arrays must have the model's layout and size, except that an empty array skips its
  // group (its parameters and moments stay). Throws rgbds::Error for a size mismatch.
  void Step(GaussianModel* model, const GaussianGradients& gradients);
  // One step of the rows `rows` only (ascending, unique, < size()), by the sparse rule above:
  // O(rows), the other rows' parameters and moments are not touched. Same checks as Step().
  void StepRows(GaussianModel* model, const GaussianGradients& gradients,
                const std::vector<std::uint32_t>& rows);

  // New Gaussians at the end, with zero moments.
  void Append(std::size_t count);
  // Keeps the rows whose keep[i] is true, in order (GaussianModel::Compact's semantics).
  void Compact(const std::vector<bool>& keep);
  // Zeroes the moments of one group (e.g. after an opacity reset, as 3DGS does).
  void ZeroMoments(AdamGroup group);

  // Reinstalls a saved state (a checkpoint): the completed steps and the moments of every array
  // in slot order (x, y, z, log_radius, opacity_logit, sh_dc, sh_rest, semantic), each of
  // size() * its stride floats, and each row's moment step (see moment_steps(); empty: every
  // row's moments are current). Throws rgbds::Error for a size mismatch, a negative step or a
  // moment step outside [0, step].
  void Restore(long long step, const std::array<std::vector<float>, 8>& first,
               const std::array<std::vector<float>, 8>& second,
               const std::vector<long long>& moment_steps = {});
  // Per row, the step at which its moments were last brought up to date (rows stepped by
  // StepRows() lag behind step() until they are stepped again). [size()]
  const std::vector<long long>& moment_steps() const { return moment_step_; }

  // Moments of one array (tests and checkpoints): array 0..2 = x, y, z for kPosition, else 0.
  const std::vector<float>& first_moment(AdamGroup group, int array = 0) const;
  const std::vector<float>& second_moment(AdamGroup group, int array = 0) const;

 private:
  // One optimised array: its moments, stride (floats per Gaussian) and group.
  struct Slot {
    AdamGroup group;
    std::size_t stride;
    std::vector<float> first;   // [N, stride]
    std::vector<float> second;  // [N, stride]
  };
  // Slots in a fixed order: x, y, z, log_radius, opacity_logit, sh_dc, sh_rest, semantic.
  static constexpr int kSlotCount = 8;

  const Slot& SlotOf(AdamGroup group, int array) const;
  void CheckStep(const GaussianModel& model, const GaussianGradients& gradients) const;
  // Decays the moments of row `row` from its moment step to step_ - 1 (before a step).
  void CatchUp(std::size_t row);

  AdamOptions options_;
  std::size_t size_ = 0;
  long long step_ = 0;
  std::array<Slot, kSlotCount> slots_;
  std::vector<long long> moment_step_;  // [N]
  bool lagging_ = false;                // some row's moment step is behind step_
};

}  // namespace rgbds

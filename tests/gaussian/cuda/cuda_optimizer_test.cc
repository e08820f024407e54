// The device Adam step, densification statistics and anchored move against the CPU code.
//
// Adam: rgbds::AdamOptimizer itself is the reference. The statistics and the move live in
// GaussianMapper's private members and are driven there by the rasterizer's gradients, which a
// test cannot inject, so their loops are copied below verbatim (members turned into parameters).
//
// Tolerances. The kernels repeat the CPU's float operations, fmas included, as GCC compiles them
// with -march=native, so on such a build the results are bit-identical. The bounds leave room for
// a CPU build that rounds where the kernels fuse: 4 ulp of the reference plus 16 float epsilons
// of the magnitude of the terms the value was summed from (tracked in double below), the error
// bound of the float recurrences whatever the evaluation order. The anchored move is done in
// double and allows 1 ulp.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "../../../src/gaussian/gaussian_mapper_internal.h"
#include "cuda/adam_step.h"
#include "cuda/device_array.h"
#include "cuda/optimizer_kernels.h"
#include "cuda_test_support.h"
#include "rgbds/core/camera.h"
#include "rgbds/core/error.h"
#include "rgbds/core/pose.h"
#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds::cuda {
namespace {

constexpr double kFloatEpsilon = std::numeric_limits<float>::epsilon();

// Slot s of a GaussianModel or GaussianGradients (AdamOptimizer's slot order), const or not.
template <typename Arrays>
auto& SlotArray(Arrays& arrays, int slot) {
  decltype(&arrays.position_x) const slots[kAdamSlotCount] = {
      &arrays.position_x,    &arrays.position_y, &arrays.position_z, &arrays.log_radius,
      &arrays.opacity_logit, &arrays.sh_dc,      &arrays.sh_rest,    &arrays.semantic};
  return *slots[slot];
}

// AdamOptimizer's (group, array) of slot s.
const std::vector<float>& FirstMoment(const AdamOptimizer& optimizer, int slot) {
  constexpr AdamGroup kGroups[kAdamSlotCount] = {
      AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kLogRadius,
      AdamGroup::kOpacity,  AdamGroup::kShDc,     AdamGroup::kShRest,   AdamGroup::kSemantic};
  return optimizer.first_moment(kGroups[slot], slot < 3 ? slot : 0);
}

const std::vector<float>& SecondMoment(const AdamOptimizer& optimizer, int slot) {
  constexpr AdamGroup kGroups[kAdamSlotCount] = {
      AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kPosition, AdamGroup::kLogRadius,
      AdamGroup::kOpacity,  AdamGroup::kShDc,     AdamGroup::kShRest,   AdamGroup::kSemantic};
  return optimizer.second_moment(kGroups[slot], slot < 3 ? slot : 0);
}

// Random parameters in their usual ranges; positions in front of a camera near the origin that
// looks along +z; anchors among keyframes 3, 7 and 11.
GaussianModel RandomModel(int sh_degree, std::size_t count, std::mt19937& random) {
  GaussianModel model(sh_degree);
  model.Append(count);
  std::uniform_real_distribution<float> lateral(-2.0f, 2.0f);
  std::uniform_real_distribution<float> depth(1.0f, 6.0f);
  std::uniform_real_distribution<float> log_radius(-5.0f, -1.0f);
  std::uniform_real_distribution<float> logit(-4.0f, 4.0f);
  std::uniform_real_distribution<float> coefficient(-1.0f, 1.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> anchor(0, 2);
  for (std::size_t i = 0; i < count; ++i) {
    model.position_x[i] = lateral(random);
    model.position_y[i] = lateral(random);
    model.position_z[i] = depth(random);
    model.log_radius[i] = log_radius(random);
    model.opacity_logit[i] = logit(random);
    model.anchor_keyframe[i] = static_cast<std::uint32_t>(3 + 4 * anchor(random));
  }
  for (float& value : model.sh_dc) value = coefficient(random);
  for (float& value : model.sh_rest) value = 0.3f * coefficient(random);
  for (float& value : model.semantic) value = unit(random);
  return model;
}

// Gradients of magnitude 1e-9 to 1e-1 (log-uniform, so that eps and the bias correction matter at
// the small end), random sign, a `zero_fraction` of them exactly zero.
void FillGradient(std::vector<float>* values, std::size_t size, double zero_fraction,
                  std::mt19937& random) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> exponent(-9.0, -1.0);
  values->resize(size);
  for (float& value : *values) {
    if (unit(random) < zero_fraction) {
      value = 0.0f;
      continue;
    }
    const double magnitude = std::pow(10.0, exponent(random));
    value = static_cast<float>(unit(random) < 0.5 ? -magnitude : magnitude);
  }
}

// Ordered integer image of a float: neighbours differ by 1, +0 and -0 coincide.
std::int64_t OrderedBits(float value) {
  std::int32_t bits = 0;
  std::memcpy(&bits, &value, sizeof(bits));
  return bits < 0 ? std::int64_t{std::numeric_limits<std::int32_t>::min()} - bits : bits;
}

std::int64_t UlpDistance(float a, float b) {
  const std::int64_t difference = OrderedBits(a) - OrderedBits(b);
  return difference < 0 ? -difference : difference;
}

// Size of one ulp at `value`.
double UlpAt(float value) {
  const float magnitude = std::fabs(value);
  return static_cast<double>(std::nextafter(magnitude, std::numeric_limits<float>::infinity()) -
                             magnitude);
}

// Every actual[i] within 4 ulp of expected[i] plus 16 float epsilons of scale[i].
void ExpectWithinBound(const std::vector<float>& actual, const std::vector<float>& expected,
                       const std::vector<double>& scale, const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  ASSERT_EQ(scale.size(), expected.size()) << what;
  std::size_t failures = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const double bound = 4.0 * UlpAt(expected[i]) + 16.0 * kFloatEpsilon * scale[i];
    const double error =
        std::fabs(static_cast<double>(actual[i]) - static_cast<double>(expected[i]));
    if (std::isfinite(actual[i]) && error <= bound) continue;
    if (++failures <= 5) {
      ADD_FAILURE() << what << "[" << i << "]: device " << actual[i] << ", CPU " << expected[i]
                    << " (" << UlpDistance(actual[i], expected[i]) << " ulp, bound " << bound
                    << ")";
    }
  }
  EXPECT_EQ(failures, 0u) << what << ": values outside the bound";
}

std::vector<double> Magnitudes(const std::vector<float>& values) {
  std::vector<double> magnitudes(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) magnitudes[i] = std::fabs(values[i]);
  return magnitudes;
}

// A model's parameter arrays on the device.
struct DeviceParameters {
  explicit DeviceParameters(const GaussianModel& model)
      : count(static_cast<int>(model.size())), sh_degree(model.sh_degree()) {
    for (int s = 0; s < kAdamSlotCount; ++s) arrays[s].Upload(SlotArray(model, s));
  }

  DeviceParametersView View() {
    DeviceParametersView view;
    view.position_x = arrays[0].data();
    view.position_y = arrays[1].data();
    view.position_z = arrays[2].data();
    view.log_radius = arrays[3].data();
    view.opacity_logit = arrays[4].data();
    view.sh_dc = arrays[5].data();
    view.sh_rest = arrays[6].data();
    view.semantic = arrays[7].data();
    view.count = count;
    view.sh_degree = sh_degree;
    return view;
  }

  std::array<DeviceArray<float>, kAdamSlotCount> arrays;  // slot s: [N, stride_s]
  int count;
  int sh_degree;
};

// Gradients on the device (an empty host array gives an empty device one). Upload() reuses the
// buffers; its copies queue behind the kernels that read the previous contents.
struct DeviceGradients {
  DeviceGradients() = default;
  explicit DeviceGradients(GaussianGradients& gradients) { Upload(gradients); }

  void Upload(GaussianGradients& gradients) {
    for (int s = 0; s < kAdamSlotCount; ++s) arrays[s].Upload(SlotArray(gradients, s));
  }

  DeviceGradientsView View() {
    DeviceGradientsView view;
    view.position_x = arrays[0].data();
    view.position_y = arrays[1].data();
    view.position_z = arrays[2].data();
    view.log_radius = arrays[3].data();
    view.opacity_logit = arrays[4].data();
    view.sh_dc = arrays[5].data();
    view.sh_rest = arrays[6].data();
    view.semantic = arrays[7].data();
    return view;
  }

  std::array<DeviceArray<float>, kAdamSlotCount> arrays;  // slot s: [N, stride_s] or empty
};

// Ten steps of AdamOptimizer and of AdamStepOnDevice from the same state, with some gradient
// arrays empty (skipped) or all zero, then every parameter and moment compared.
void ExpectAdamMatchesCpu(int sh_degree, std::size_t count, const AdamOptions& options,
                          long long start_step, std::uint32_t seed) {
  std::mt19937 random(seed);
  GaussianModel cpu_model = RandomModel(sh_degree, count, random);
  AdamOptimizer cpu(options, cpu_model);
  DeviceParameters parameters(cpu_model);
  std::array<DeviceArray<float>, kAdamSlotCount> first;   // slot s: [N, stride_s]
  std::array<DeviceArray<float>, kAdamSlotCount> second;  // slot s: [N, stride_s]
  // Magnitude of the terms each value was summed from, for the bound (see the file comment).
  std::array<std::vector<double>, kAdamSlotCount> first_scale;
  std::array<std::vector<double>, kAdamSlotCount> parameter_scale;
  {
    std::array<std::vector<float>, 8> first_start;
    std::array<std::vector<float>, 8> second_start;
    std::uniform_real_distribution<float> moment(-1e-2f, 1e-2f);
    for (int s = 0; s < kAdamSlotCount; ++s) {
      const std::size_t size = count * AdamSlotStride(s, sh_degree);
      first_start[s].assign(size, 0.0f);
      second_start[s].assign(size, 0.0f);
      if (start_step > 0) {
        for (float& value : first_start[s]) value = moment(random);
        for (float& value : second_start[s]) {
          const float root = moment(random);
          value = root * root;
        }
      }
      first[s].Upload(first_start[s]);
      second[s].Upload(second_start[s]);
      first_scale[s] = Magnitudes(first_start[s]);
      parameter_scale[s].assign(size, 0.0);
    }
    cpu.Restore(start_step, first_start, second_start);
  }
  DeviceMomentsView moments;
  for (int s = 0; s < kAdamSlotCount; ++s) {
    moments.first[s] = first[s].data();
    moments.second[s] = second[s].data();
  }

  DeviceGradients device_gradients;
  for (int k = 0; k < 10; ++k) {
    GaussianGradients gradients;
    for (int s = 0; s < kAdamSlotCount; ++s) {
      const std::size_t size = count * AdamSlotStride(s, sh_degree);
      const bool empty = s == 7 || (s == 3 && k % 2 == 1);
      const double zero_fraction = s == 4 && k == 3 ? 1.0 : 0.15;
      if (!empty) FillGradient(&SlotArray(gradients, s), size, zero_fraction, random);
    }
    bool skip[kAdamSlotCount];
    for (int s = 0; s < kAdamSlotCount; ++s) skip[s] = SlotArray(gradients, s).empty();

    const DeviceAdamStep step = MakeDeviceAdamStep(options, cpu.step() + 1, skip);
    device_gradients.Upload(gradients);
    AdamStepOnDevice(parameters.View(), device_gradients.View(), moments, step);
    cpu.Step(&cpu_model, gradients);

    for (int s = 0; s < kAdamSlotCount; ++s) {
      if (skip[s]) continue;
      const std::vector<float>& g = SlotArray(gradients, s);
      const std::vector<float>& v = SecondMoment(cpu, s);
      for (std::size_t i = 0; i < g.size(); ++i) {
        first_scale[s][i] =
            options.beta1 * first_scale[s][i] + (1.0 - options.beta1) * std::fabs(g[i]);
        parameter_scale[s][i] +=
            step.step_size[s] * first_scale[s][i] /
            (std::sqrt(static_cast<double>(v[i])) * step.inverse_sqrt_bias_correction2 +
             step.epsilon);
      }
    }
  }
  Synchronize("Adam steps");

  const char* const names[kAdamSlotCount] = {"position_x", "position_y",    "position_z",
                                             "log_radius", "opacity_logit", "sh_dc",
                                             "sh_rest",    "semantic"};
  for (int s = 0; s < kAdamSlotCount; ++s) {
    const std::string name = names[s];
    ExpectWithinBound(parameters.arrays[s].Download(), SlotArray(cpu_model, s), parameter_scale[s],
                      name);
    ExpectWithinBound(first[s].Download(), FirstMoment(cpu, s), first_scale[s],
                      name + " first moment");
    ExpectWithinBound(second[s].Download(), SecondMoment(cpu, s), Magnitudes(SecondMoment(cpu, s)),
                      name + " second moment");
  }
}

TEST(CudaOptimizerTest, AdamMatchesCpuFromZeroMomentsAtShDegree0) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  AdamOptions options;
  options.scene_extent = 2.5;
  // The position rate decays over the first 7 steps and then holds: both parts of the schedule.
  options.position.max_steps = 7;
  ExpectAdamMatchesCpu(/*sh_degree=*/0, /*count=*/3000, options, /*start_step=*/0, 11);
}

TEST(CudaOptimizerTest, AdamMatchesCpuFromRestoredStateAtShDegree3) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  AdamOptions options;
  options.scene_extent = 0.7;
  options.epsilon = 1e-8;
  ExpectAdamMatchesCpu(/*sh_degree=*/3, /*count=*/2000, options, /*start_step=*/4321, 12);
}

TEST(CudaOptimizerTest, AdamRejectsAMissingPointerOfASlotItSteps) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 random(13);
  const GaussianModel model = RandomModel(0, 100, random);
  DeviceParameters parameters(model);
  std::array<DeviceArray<float>, 3> zeros;  // gradient, first and second moment of x: [N] each
  for (DeviceArray<float>& array : zeros) {
    array.Resize(100);
    array.Zero();
  }
  DeviceGradientsView gradients;
  gradients.position_x = zeros[0].data();
  DeviceMomentsView moments;
  moments.first[0] = zeros[1].data();
  moments.second[0] = zeros[2].data();
  bool skip[kAdamSlotCount] = {false, true, true, true, true, true, true, true};
  const DeviceAdamStep only_x = MakeDeviceAdamStep(AdamOptions{}, 1, skip);
  skip[1] = false;
  const DeviceAdamStep with_y = MakeDeviceAdamStep(AdamOptions{}, 1, skip);
  EXPECT_NO_THROW(AdamStepOnDevice(parameters.View(), gradients, moments, only_x));
  EXPECT_THROW(AdamStepOnDevice(parameters.View(), gradients, moments, with_y), Error);
  Synchronize("Adam step");
}

TEST(CudaOptimizerTest, DensifyStatisticsMatchCpu) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 random(21);
  constexpr std::size_t kCount = 4000;
  const GaussianModel model = RandomModel(0, kCount, random);
  DeviceParameters parameters(model);

  std::vector<float> gradient_sum(kCount);
  std::vector<std::uint32_t> visible_count(kCount);
  std::vector<long long> last_visible(kCount);
  std::uniform_real_distribution<float> sum(0.0f, 1e-2f);
  std::uniform_int_distribution<std::uint32_t> visible(0, 50);
  std::uniform_int_distribution<long long> iteration(0, 100);
  for (std::size_t i = 0; i < kCount; ++i) {
    gradient_sum[i] = sum(random);
    visible_count[i] = visible(random);
    last_visible[i] = iteration(random);
  }
  DeviceArray<float> device_sum;               // [N]
  DeviceArray<std::uint32_t> device_visible;   // [N]
  DeviceArray<long long> device_last_visible;  // [N]
  device_sum.Upload(gradient_sum);
  device_visible.Upload(visible_count);
  device_last_visible.Upload(last_visible);
  std::vector<double> sum_scale = Magnitudes(gradient_sum);

  const PinholeCamera camera(640, 480, 525.0, 531.0, 319.5, 239.5);
  const Pose views[2] = {
      MakePose(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, -1.0, 0.2).normalized()).matrix(),
               Eigen::Vector3d(0.1, -0.2, 0.4)),
      MakePose(Eigen::AngleAxisd(-0.35, Eigen::Vector3d(1.0, 0.4, -0.5).normalized()).matrix(),
               Eigen::Vector3d(-0.3, 0.05, 0.8))};
  std::size_t touched = 0;
  for (int k = 0; k < 2; ++k) {
    GaussianGradients gradients;
    gradients.ResetFor(model);
    FillGradient(&gradients.position_x, kCount, 0.05, random);
    FillGradient(&gradients.position_y, kCount, 0.05, random);
    FillGradient(&gradients.position_z, kCount, 0.05, random);
    FillGradient(&gradients.opacity_logit, kCount, 0.3, random);
    // -0 compares equal to 0 on both sides: such a Gaussian did not composite either.
    for (std::size_t i = 0; i < kCount; i += 97) gradients.opacity_logit[i] = -0.0f;
    const RenderView view{camera, views[k]};
    const long long now = 120 + k;

    DeviceGradients device_gradients(gradients);
    AccumulateDensifyStatisticsOnDevice(ReadOnlyView(parameters.View()), device_gradients.View(),
                                        MakeDensifyView(view), now, device_sum.data(),
                                        device_visible.data(), device_last_visible.data());
    // The CPU side is the mapper's own function, over every row as the CUDA back-end lists them.
    gradients.all_rows = true;
    mapper_internal::AccumulateViewSpaceGradients(model, gradients, view, now, /*threads=*/1,
                                                  &gradient_sum, &visible_count, &last_visible);
    Synchronize("densify statistics");

    const Eigen::Matrix3d rotation = view.T_cam_world.linear();
    const double pixels_per_unit =
        0.5 * camera.width() / camera.fx() + 0.5 * camera.height() / camera.fy();
    for (std::size_t i = 0; i < kCount; ++i) {
      if (gradients.opacity_logit[i] == 0.0f) continue;
      ++touched;
      const Eigen::Vector3d p(model.position_x[i], model.position_y[i], model.position_z[i]);
      const double z = rotation.row(2).dot(p) + view.T_cam_world.translation().z();
      const double g = std::fabs(gradients.position_x[i]) + std::fabs(gradients.position_y[i]) +
                       std::fabs(gradients.position_z[i]);
      sum_scale[i] += std::fabs(z) * g * pixels_per_unit;
    }
  }
  ASSERT_GT(touched, kCount / 2);  // both kinds of Gaussian are present
  ASSERT_LT(touched, 2 * kCount);

  ExpectWithinBound(device_sum.Download(), gradient_sum, sum_scale, "gradient_sum");
  EXPECT_EQ(device_visible.Download(), visible_count);
  EXPECT_EQ(device_last_visible.Download(), last_visible);
}

TEST(CudaOptimizerTest, AnchoredMoveMatchesCpu) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 random(31);
  constexpr std::size_t kCount = 5000;
  constexpr std::uint32_t kKeyframe = 7;
  GaussianModel model = RandomModel(0, kCount, random);
  DeviceParameters parameters(model);
  DeviceArray<std::uint32_t> anchors;  // [N]
  anchors.Upload(model.anchor_keyframe);
  const GaussianModel before = model;

  const Pose correction =
      MakePose(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.5, 1.0, -0.3).normalized()).matrix(),
               Eigen::Vector3d(0.2, -0.1, 0.05));
  double rotation_row_major[9];
  double translation_array[3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rotation_row_major[3 * r + c] = correction.linear()(r, c);
    translation_array[r] = correction.translation()(r);
  }
  MoveAnchoredGaussiansOnDevice(parameters.View(), anchors.data(), kKeyframe, rotation_row_major,
                                translation_array);

  // GaussianMapper::UpdateKeyframePose's loop, verbatim but for its members.
  const Eigen::Matrix3d rotation = correction.linear();
  const Eigen::Vector3d translation = correction.translation();
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (model.anchor_keyframe[i] != kKeyframe) continue;
    const Eigen::Vector3d p(model.position_x[i], model.position_y[i], model.position_z[i]);
    const Eigen::Vector3d moved = rotation * p + translation;
    model.position_x[i] = static_cast<float>(moved.x());
    model.position_y[i] = static_cast<float>(moved.y());
    model.position_z[i] = static_cast<float>(moved.z());
  }

  std::size_t anchored = 0;
  std::size_t failures = 0;
  for (int s = 0; s < 3; ++s) {
    const std::vector<float> device = parameters.arrays[s].Download();
    const std::vector<float>& cpu = SlotArray(model, s);
    const std::vector<float>& original = SlotArray(before, s);
    ASSERT_EQ(device.size(), kCount);
    for (std::size_t i = 0; i < kCount; ++i) {
      const bool moves = model.anchor_keyframe[i] == kKeyframe;
      anchored += moves ? 1 : 0;
      // Non-anchored rows must be untouched bit for bit; moved ones within 1 ulp.
      const std::int64_t allowed = moves ? 1 : 0;
      if (UlpDistance(device[i], cpu[i]) <= allowed &&
          (moves || OrderedBits(device[i]) == OrderedBits(original[i]))) {
        continue;
      }
      if (++failures <= 5) {
        ADD_FAILURE() << "position " << s << " of Gaussian " << i << " (anchor "
                      << model.anchor_keyframe[i] << "): device " << device[i] << ", CPU " << cpu[i]
                      << ", before " << original[i];
      }
    }
  }
  EXPECT_EQ(failures, 0u);
  EXPECT_GT(anchored, 0u);
  EXPECT_LT(anchored, 3 * kCount);
  EXPECT_NE(SlotArray(model, 0), SlotArray(before, 0));  // the correction moves something
}

TEST(CudaOptimizerTest, EmptyModelIsANoOp) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  const std::vector<float> values = {1.0f, 2.0f, 3.0f, 4.0f};
  DeviceArray<float> sentinel;  // [4]
  sentinel.Upload(values);
  DeviceArray<std::uint32_t> anchors;  // [4]
  anchors.Upload(std::vector<std::uint32_t>(4, 0u));

  DeviceParametersView parameters;
  parameters.position_x = sentinel.data();
  parameters.count = 0;
  DeviceGradientsView gradients;
  gradients.position_x = sentinel.data();
  gradients.opacity_logit = sentinel.data();
  DeviceMomentsView moments;
  moments.first[0] = sentinel.data();
  moments.second[0] = sentinel.data();
  const bool skip[kAdamSlotCount] = {};
  const double rotation[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  const double translation[3] = {5, 5, 5};

  EXPECT_NO_THROW(
      AdamStepOnDevice(parameters, gradients, moments, MakeDeviceAdamStep(AdamOptions{}, 1, skip)));
  EXPECT_NO_THROW(AccumulateDensifyStatisticsOnDevice(ReadOnlyView(parameters), gradients,
                                                      DensifyView{}, 1, nullptr, nullptr, nullptr));
  EXPECT_NO_THROW(
      MoveAnchoredGaussiansOnDevice(parameters, anchors.data(), 0, rotation, translation));
  Synchronize("empty model");
  EXPECT_EQ(sentinel.Download(), values);
}

}  // namespace
}  // namespace rgbds::cuda

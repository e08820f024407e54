#include "cuda/loss_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "cuda/device_array.h"
#include "cuda_test_support.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/losses.h"
#include "rgbds/gaussian/rasterizer.h"

// The device losses against the CPU ones of losses.h, which are themselves tested against
// double-precision references and finite differences (losses_test.cc).
//
// Tolerances. L1 and depth L1 do the same float operations per element as the CPU, so their
// gradients must be bit-identical, and their losses differ only in the order of a double sum
// (relative 1e-12). The SSIM filters add the same terms in the same order, but nvcc contracts
// a * b + c into fused multiply-adds where GCC (ISO mode) does not, so every float of the SSIM
// pipeline may differ by an ulp or so; the cancellations in the variances amplify that for a few
// pixels. Mean SSIM is O(1) and an average: 1e-6 absolute (one wrong pixel of a 160 x 120 x 3
// image moves it by ~1e-5). A gradient element is bounded by 1e-4 of the image's largest
// CPU gradient element (an indexing or formula error is of the order of that largest element).

namespace rgbds::cuda {
namespace {

constexpr double kSumTolerance = 1e-12;      // relative, double sums in another order
constexpr double kSsimTolerance = 1e-6;      // absolute, mean SSIM and the terms using it
constexpr double kGradientTolerance = 1e-4;  // relative to max |CPU gradient| of the image
constexpr float kUnwrittenSentinel = 5.0f;   // prefilled where a kernel must overwrite or skip

struct ImageShape {
  int width;
  int height;
  int channels;
};

FloatImage RandomImage(int width, int height, int channels, std::mt19937* rng, float low,
                       float high) {
  std::uniform_real_distribution<float> value(low, high);
  FloatImage image(width, height, channels);
  for (float& v : image.data) v = value(*rng);
  return image;
}

// A target resembling `rendered` (SSIM neither ~0 nor ~1), equal to it at every
// `tie_every`-th element (the L1 subgradient 0 at equality).
FloatImage NoisyCopy(const FloatImage& rendered, std::mt19937* rng, float amplitude,
                     int tie_every) {
  std::uniform_real_distribution<float> noise(-amplitude, amplitude);
  FloatImage target = rendered;
  for (std::size_t i = 0; i < target.data.size(); ++i) {
    if (i % tie_every != 0) target.data[i] += noise(*rng);
  }
  return target;
}

// Depth measurements with every kind of hole DepthL1Loss leaves out: NaN, 0, negative, +-inf.
FloatImage DepthTarget(const FloatImage& rendered, std::mt19937* rng) {
  FloatImage target = NoisyCopy(rendered, rng, 0.3f, 13);
  for (std::size_t i = 0; i < target.data.size(); ++i) {
    switch (i % 11) {
      case 2:
        target.data[i] = std::numeric_limits<float>::quiet_NaN();
        break;
      case 4:
        target.data[i] = 0.0f;
        break;
      case 6:
        target.data[i] = -1.5f;
        break;
      case 8:
        target.data[i] = std::numeric_limits<float>::infinity();
        break;
      case 10:
        target.data[i] = -std::numeric_limits<float>::infinity();
        break;
      default:
        break;
    }
  }
  return target;
}

bool ValidDepth(float target) { return std::isfinite(target) && target > 0.0f; }

DeviceArray<float> ToDevice(const FloatImage& image) {
  DeviceArray<float> device;
  device.Upload(image.data);
  return device;
}

DeviceArray<float> Filled(std::size_t size, float value) {
  DeviceArray<float> device;
  device.Upload(std::vector<float>(size, value));
  return device;
}

// Every element of `actual` within relative_bound * max|expected| of `expected` (exactly equal
// when relative_bound is 0 or `expected` is all zero); reports the first few differences.
void ExpectImagesNear(const std::vector<float>& expected, const std::vector<float>& actual,
                      double relative_bound, const char* what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  double scale = 0.0;
  for (float value : expected) scale = std::max(scale, std::abs(static_cast<double>(value)));
  const double bound = relative_bound * scale;
  std::size_t failures = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const double difference = std::abs(static_cast<double>(actual[i]) - expected[i]);
    if (!(difference <= bound)) {  // NaN fails too
      if (++failures <= 5) {
        ADD_FAILURE() << what << ": element " << i << " is " << actual[i] << ", expected "
                      << expected[i] << " (bound " << bound << ")";
      }
    }
  }
  EXPECT_EQ(failures, 0u) << what << ": elements out of bound, of " << expected.size();
}

void ExpectRelativeNear(double actual, double expected, double relative, const char* what) {
  EXPECT_NEAR(actual, expected, relative * std::abs(expected) + 1e-300) << what;
}

void ExpectTermsMatch(const DeviceLossTerms& device, const TrainingLossTerms& cpu) {
  ExpectRelativeNear(device.rgb_l1, cpu.rgb_l1, kSumTolerance, "rgb_l1");
  EXPECT_NEAR(device.rgb_ssim, cpu.rgb_ssim, kSsimTolerance) << "rgb_ssim";
  EXPECT_NEAR(device.rgb, cpu.rgb, kSsimTolerance) << "rgb";
  ExpectRelativeNear(device.depth, cpu.depth, kSumTolerance, "depth");
  EXPECT_EQ(device.depth_valid_count, cpu.depth_valid_count);
  ExpectRelativeNear(device.semantic_l1, cpu.semantic_l1, kSumTolerance, "semantic_l1");
  EXPECT_NEAR(device.semantic_ssim, cpu.semantic_ssim, kSsimTolerance) << "semantic_ssim";
  EXPECT_NEAR(device.semantic, cpu.semantic, kSsimTolerance) << "semantic";
  // total = rgb + w_d depth + w_s semantic with w_s up to 2 here.
  EXPECT_NEAR(device.total, cpu.total, 4 * kSsimTolerance) << "total";
}

TEST(CudaLossTest, L1MatchesCpuLossAndGradient) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(11);
  // 640 x 480 x 3 has more elements than the 1024 x 256 threads of the reduction grid.
  for (const ImageShape shape : {ImageShape{37, 29, 3}, ImageShape{160, 120, 3},
                                 ImageShape{640, 480, 3}, ImageShape{1, 1, 1}}) {
    SCOPED_TRACE(testing::Message() << shape.width << "x" << shape.height << "x" << shape.channels);
    const FloatImage rendered = RandomImage(shape.width, shape.height, shape.channels, &rng, 0, 1);
    const FloatImage target = NoisyCopy(rendered, &rng, 0.2f, 7);
    const float weight = 0.7f;
    FloatImage cpu_gradient(shape.width, shape.height, shape.channels);
    const double cpu_loss = L1Loss(rendered, target, weight, &cpu_gradient);

    const DeviceArray<float> device_rendered = ToDevice(rendered);
    const DeviceArray<float> device_target = ToDevice(target);
    DeviceArray<float> device_gradient = Filled(rendered.data.size(), kUnwrittenSentinel);
    const double loss = DeviceL1(device_rendered.data(), device_target.data(), rendered.data.size(),
                                 weight, device_gradient.data());
    ExpectRelativeNear(loss, cpu_loss, kSumTolerance, "L1 loss");
    const std::vector<float> gradient = device_gradient.Download();
    ExpectImagesNear(cpu_gradient.data, gradient, 0.0, "L1 gradient");
    EXPECT_EQ(gradient[0], 0.0f) << "element 0 is a tie: subgradient 0";

    const double loss_only = DeviceL1(device_rendered.data(), device_target.data(),
                                      rendered.data.size(), weight, nullptr);
    EXPECT_EQ(loss_only, loss);
  }
}

TEST(CudaLossTest, DepthL1MasksInvalidTargetsLikeCpu) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(12);
  for (const ImageShape shape : {ImageShape{37, 29, 1}, ImageShape{160, 120, 1}}) {
    SCOPED_TRACE(testing::Message() << shape.width << "x" << shape.height);
    const FloatImage rendered = RandomImage(shape.width, shape.height, 1, &rng, 0.5f, 4.0f);
    const FloatImage target = DepthTarget(rendered, &rng);
    const float weight = 0.6f;
    FloatImage cpu_gradient(shape.width, shape.height, 1);
    const DepthLossResult cpu = DepthL1Loss(rendered, target, weight, &cpu_gradient);
    ASSERT_GT(cpu.valid_count, 0u);
    ASSERT_LT(cpu.valid_count, rendered.data.size());

    const DeviceArray<float> device_rendered = ToDevice(rendered);
    const DeviceArray<float> device_target = ToDevice(target);
    DeviceArray<float> device_gradient = Filled(rendered.data.size(), kUnwrittenSentinel);
    const DeviceDepthLossResult result =
        DeviceDepthL1(device_rendered.data(), device_target.data(), rendered.data.size(), weight,
                      device_gradient.data());
    ExpectRelativeNear(result.loss, cpu.loss, kSumTolerance, "depth loss");
    EXPECT_EQ(result.valid_count, cpu.valid_count);
    const std::vector<float> gradient = device_gradient.Download();
    ExpectImagesNear(cpu_gradient.data, gradient, 0.0, "depth gradient");
    std::size_t invalid_nonzero = 0;
    for (std::size_t i = 0; i < gradient.size(); ++i) {
      if (!ValidDepth(target.data[i]) && gradient[i] != 0.0f) ++invalid_nonzero;
    }
    EXPECT_EQ(invalid_nonzero, 0u) << "pixels without a valid target must get a zero gradient";
  }
}

TEST(CudaLossTest, DepthL1WithoutValidTargetIsZero) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  const int width = 23, height = 9;
  FloatImage rendered(width, height, 1, 2.0f);
  FloatImage target(width, height, 1, 0.0f);
  target.data[3] = std::numeric_limits<float>::quiet_NaN();
  target.data[5] = -std::numeric_limits<float>::infinity();
  const DeviceArray<float> device_rendered = ToDevice(rendered);
  const DeviceArray<float> device_target = ToDevice(target);
  DeviceArray<float> device_gradient = Filled(rendered.data.size(), kUnwrittenSentinel);
  const DeviceDepthLossResult result =
      DeviceDepthL1(device_rendered.data(), device_target.data(), rendered.data.size(), 1.0f,
                    device_gradient.data());
  EXPECT_EQ(result.loss, 0.0);
  EXPECT_EQ(result.valid_count, 0u);
  ExpectImagesNear(std::vector<float>(rendered.data.size(), 0.0f), device_gradient.Download(), 0.0,
                   "gradient without valid pixels");
}

TEST(CudaLossTest, SsimMatchesCpuValueAndGradient) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(13);
  // Several 32 x 16 tiles with partial ones; one row and column past a tile; smaller than the
  // window and than one tile.
  for (const ImageShape shape : {ImageShape{37, 29, 3}, ImageShape{160, 120, 3},
                                 ImageShape{33, 17, 2}, ImageShape{4, 3, 1}}) {
    SCOPED_TRACE(testing::Message() << shape.width << "x" << shape.height << "x" << shape.channels);
    const FloatImage rendered = RandomImage(shape.width, shape.height, shape.channels, &rng, 0, 1);
    const FloatImage target = NoisyCopy(rendered, &rng, 0.2f, 7);
    const float weight = 0.75f;
    SsimEvaluator cpu_ssim(1);
    FloatImage cpu_gradient(shape.width, shape.height, shape.channels);
    const double cpu_value = cpu_ssim.Evaluate(rendered, target, weight, &cpu_gradient);
    const double cpu_value_forward_only = cpu_ssim.Evaluate(rendered, target);

    const DeviceArray<float> device_rendered = ToDevice(rendered);
    const DeviceArray<float> device_target = ToDevice(target);
    const std::size_t count = rendered.data.size();
    DeviceArray<float> device_gradient = Filled(count, 0.0f);
    const double value =
        DeviceSsim(shape.width, shape.height, shape.channels, device_rendered.data(),
                   device_target.data(), weight, device_gradient.data());
    EXPECT_NEAR(value, cpu_value, kSsimTolerance);
    const std::vector<float> gradient = device_gradient.Download();
    ExpectImagesNear(cpu_gradient.data, gradient, kGradientTolerance, "SSIM gradient");

    const double value_forward_only =
        DeviceSsim(shape.width, shape.height, shape.channels, device_rendered.data(),
                   device_target.data(), weight, nullptr);
    EXPECT_NEAR(value_forward_only, cpu_value_forward_only, kSsimTolerance);

    // The gradient is added: on top of 0.5 everywhere it is the same up to one rounding.
    const float base = 0.5f;
    DeviceArray<float> device_sum = Filled(count, base);
    DeviceSsim(shape.width, shape.height, shape.channels, device_rendered.data(),
               device_target.data(), weight, device_sum.data());
    const std::vector<float> sum = device_sum.Download();
    std::size_t not_added = 0;
    for (std::size_t i = 0; i < count; ++i) {
      const double added = static_cast<double>(sum[i]) - base;
      if (!(std::abs(added - gradient[i]) <= 1e-6 * (1.0 + std::abs(gradient[i])))) ++not_added;
    }
    EXPECT_EQ(not_added, 0u) << "DeviceSsim must add into the gradient";
  }
}

// The rasterizer outputs and targets of one view.
struct LossImages {
  RenderOutput rendered;
  FloatImage target_rgb, target_depth, target_semantic;
};

LossImages RandomLossImages(int width, int height, std::mt19937* rng) {
  LossImages images;
  images.rendered.rgb = RandomImage(width, height, 3, rng, 0.0f, 1.0f);
  images.rendered.depth = RandomImage(width, height, 1, rng, 0.5f, 4.0f);
  images.rendered.semantic = RandomImage(width, height, 3, rng, 0.0f, 1.0f);
  images.target_rgb = NoisyCopy(images.rendered.rgb, rng, 0.2f, 7);
  images.target_depth = DepthTarget(images.rendered.depth, rng);
  images.target_semantic = NoisyCopy(images.rendered.semantic, rng, 0.3f, 5);
  return images;
}

// The same images in device memory, with gradient buffers prefilled with the sentinel.
struct DeviceLossImages {
  DeviceArray<float> rendered_rgb, rendered_depth, rendered_semantic;
  DeviceArray<float> target_rgb, target_depth, target_semantic;
  DeviceArray<float> grad_rgb, grad_depth, grad_semantic;

  explicit DeviceLossImages(const LossImages& images)
      : rendered_rgb(ToDevice(images.rendered.rgb)),
        rendered_depth(ToDevice(images.rendered.depth)),
        rendered_semantic(ToDevice(images.rendered.semantic)),
        target_rgb(ToDevice(images.target_rgb)),
        target_depth(ToDevice(images.target_depth)),
        target_semantic(ToDevice(images.target_semantic)),
        grad_rgb(Filled(images.rendered.rgb.data.size(), kUnwrittenSentinel)),
        grad_depth(Filled(images.rendered.depth.data.size(), kUnwrittenSentinel)),
        grad_semantic(Filled(images.rendered.semantic.data.size(), kUnwrittenSentinel)) {}
};

DeviceLossOptions ToDeviceOptions(const TrainingLossOptions& options) {
  DeviceLossOptions device;
  device.rgb_ssim_lambda = options.rgb_ssim_lambda;
  device.semantic_ssim_lambda = options.semantic_ssim_lambda;
  device.use_depth = options.use_depth;
  device.use_semantic = options.use_semantic;
  device.depth_weight = options.depth_weight;
  device.semantic_weight = options.semantic_weight;
  return device;
}

std::vector<TrainingLossOptions> OptionSets() {
  TrainingLossOptions defaults;
  TrainingLossOptions weighted;
  weighted.rgb_ssim_lambda = 0.3f;
  weighted.semantic_ssim_lambda = 0.1f;
  weighted.depth_weight = 0.5f;
  weighted.semantic_weight = 2.0f;
  // The extremes: no colour L1, no semantic SSIM, a zero-weighted depth term.
  TrainingLossOptions extremes;
  extremes.rgb_ssim_lambda = 1.0f;
  extremes.semantic_ssim_lambda = 0.0f;
  extremes.depth_weight = 0.0f;
  extremes.semantic_weight = 0.5f;
  return {defaults, weighted, extremes};
}

TEST(CudaLossTest, TrainingLossMatchesCpuTermsAndGradients) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(14);
  for (const TrainingLossOptions& cpu_options : OptionSets()) {
    SCOPED_TRACE(testing::Message() << "lambda_r " << cpu_options.rgb_ssim_lambda << " lambda_s "
                                    << cpu_options.semantic_ssim_lambda);
    TrainingLoss cpu_loss(cpu_options);
    // One object for both sizes, the larger first: scratch sized for 160 x 120 is reused.
    DeviceTrainingLoss device_loss(ToDeviceOptions(cpu_options));
    for (const auto& [width, height] : {std::pair{160, 120}, std::pair{37, 29}}) {
      SCOPED_TRACE(testing::Message() << width << "x" << height);
      const LossImages images = RandomLossImages(width, height, &rng);
      RenderOutputGradients cpu_gradients;
      const TrainingLossTerms cpu_terms =
          cpu_loss.Evaluate(images.rendered, images.target_rgb, images.target_depth,
                            images.target_semantic, &cpu_gradients);
      ASSERT_GT(cpu_terms.depth_valid_count, 0u);

      DeviceLossImages device(images);
      device_loss.Evaluate(width, height, device.rendered_rgb.data(), device.rendered_depth.data(),
                           device.rendered_semantic.data(), device.target_rgb.data(),
                           device.target_depth.data(), device.target_semantic.data(),
                           device.grad_rgb.data(), device.grad_depth.data(),
                           device.grad_semantic.data());
      EXPECT_TRUE(device_loss.depth_on());
      EXPECT_TRUE(device_loss.semantic_on());
      ExpectTermsMatch(device_loss.Terms(), cpu_terms);
      ExpectImagesNear(cpu_gradients.rgb.data, device.grad_rgb.Download(), kGradientTolerance,
                       "rgb gradient");
      // Depth: only L1 (bit-identical), semantic: L1 and SSIM.
      ExpectImagesNear(cpu_gradients.depth.data, device.grad_depth.Download(), 0.0,
                       "depth gradient");
      ExpectImagesNear(cpu_gradients.semantic.data, device.grad_semantic.Download(),
                       kGradientTolerance, "semantic gradient");
    }
  }
}

TEST(CudaLossTest, TermsAreOffWithoutTargetsOrWhenDisabled) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(15);
  const int width = 37, height = 29;
  const LossImages images = RandomLossImages(width, height, &rng);
  const std::vector<float> untouched_plane(static_cast<std::size_t>(width) * height,
                                           kUnwrittenSentinel);
  const std::vector<float> untouched_colour(3 * untouched_plane.size(), kUnwrittenSentinel);

  struct Case {
    const char* name;
    bool give_depth, give_semantic;  // pass the target (and rendered) image
    bool use_depth, use_semantic;    // the options
  };
  for (const Case& test_case : {Case{"no target depth", false, true, true, true},
                                Case{"no target semantic", true, false, true, true},
                                Case{"no targets", false, false, true, true},
                                Case{"both switched off", true, true, false, false}}) {
    SCOPED_TRACE(test_case.name);
    TrainingLossOptions cpu_options;
    cpu_options.use_depth = test_case.give_depth && test_case.use_depth;
    cpu_options.use_semantic = test_case.give_semantic && test_case.use_semantic;
    cpu_options.depth_weight = 0.7f;
    RenderOutputGradients cpu_gradients;
    const TrainingLossTerms cpu_terms =
        TrainingLoss(cpu_options)
            .Evaluate(images.rendered, images.target_rgb, images.target_depth,
                      images.target_semantic, &cpu_gradients);

    DeviceLossOptions options;
    options.use_depth = test_case.use_depth;
    options.use_semantic = test_case.use_semantic;
    options.depth_weight = 0.7f;
    DeviceTrainingLoss device_loss(options);
    DeviceLossImages device(images);
    // A term without its target needs no rendered image either.
    device_loss.Evaluate(
        width, height, device.rendered_rgb.data(),
        test_case.give_depth ? device.rendered_depth.data() : nullptr,
        test_case.give_semantic ? device.rendered_semantic.data() : nullptr,
        device.target_rgb.data(), test_case.give_depth ? device.target_depth.data() : nullptr,
        test_case.give_semantic ? device.target_semantic.data() : nullptr, device.grad_rgb.data(),
        device.grad_depth.data(), device.grad_semantic.data());
    EXPECT_EQ(device_loss.depth_on(), cpu_options.use_depth);
    EXPECT_EQ(device_loss.semantic_on(), cpu_options.use_semantic);
    const DeviceLossTerms terms = device_loss.Terms();
    ExpectTermsMatch(terms, cpu_terms);
    ExpectImagesNear(cpu_gradients.rgb.data, device.grad_rgb.Download(), kGradientTolerance,
                     "rgb gradient");
    if (cpu_options.use_depth) {
      EXPECT_GT(terms.depth, 0.0);
      ExpectImagesNear(cpu_gradients.depth.data, device.grad_depth.Download(), 0.0,
                       "depth gradient");
    } else {
      EXPECT_EQ(terms.depth, 0.0);
      EXPECT_EQ(terms.depth_valid_count, 0u);
      EXPECT_EQ(device.grad_depth.Download(), untouched_plane) << "depth gradient written";
    }
    if (cpu_options.use_semantic) {
      EXPECT_GT(terms.semantic, 0.0);
      ExpectImagesNear(cpu_gradients.semantic.data, device.grad_semantic.Download(),
                       kGradientTolerance, "semantic gradient");
    } else {
      EXPECT_EQ(terms.semantic_l1, 0.0);
      EXPECT_EQ(terms.semantic_ssim, 0.0);
      EXPECT_EQ(terms.semantic, 0.0);
      EXPECT_EQ(device.grad_semantic.Download(), untouched_colour) << "semantic gradient written";
    }
    if (!cpu_options.use_depth && !cpu_options.use_semantic) {
      EXPECT_EQ(terms.total, terms.rgb);
    }
  }
}

TEST(CudaLossTest, RepeatedEvaluationsAreBitIdentical) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  std::mt19937 rng(16);
  const int width = 160, height = 120;
  const LossImages images = RandomLossImages(width, height, &rng);
  DeviceTrainingLoss first_loss, second_loss;
  DeviceLossImages first(images), second(images);
  const auto evaluate = [&](DeviceTrainingLoss* loss, DeviceLossImages* device) {
    loss->Evaluate(width, height, device->rendered_rgb.data(), device->rendered_depth.data(),
                   device->rendered_semantic.data(), device->target_rgb.data(),
                   device->target_depth.data(), device->target_semantic.data(),
                   device->grad_rgb.data(), device->grad_depth.data(),
                   device->grad_semantic.data());
    return loss->Terms();
  };
  const DeviceLossTerms once = evaluate(&first_loss, &first);
  const std::vector<float> rgb_once = first.grad_rgb.Download();
  const std::vector<float> depth_once = first.grad_depth.Download();
  const std::vector<float> semantic_once = first.grad_semantic.Download();
  // Twice with the same object (its scratch holds the first call's values), once with another.
  for (DeviceTrainingLoss* loss : {&first_loss, &second_loss}) {
    DeviceLossImages* device = loss == &first_loss ? &first : &second;
    const DeviceLossTerms again = evaluate(loss, device);
    EXPECT_EQ(again.rgb_l1, once.rgb_l1);
    EXPECT_EQ(again.rgb_ssim, once.rgb_ssim);
    EXPECT_EQ(again.rgb, once.rgb);
    EXPECT_EQ(again.depth, once.depth);
    EXPECT_EQ(again.depth_valid_count, once.depth_valid_count);
    EXPECT_EQ(again.semantic_l1, once.semantic_l1);
    EXPECT_EQ(again.semantic_ssim, once.semantic_ssim);
    EXPECT_EQ(again.semantic, once.semantic);
    EXPECT_EQ(again.total, once.total);
    EXPECT_EQ(device->grad_rgb.Download(), rgb_once);
    EXPECT_EQ(device->grad_depth.Download(), depth_once);
    EXPECT_EQ(device->grad_semantic.Download(), semantic_once);
  }
}

TEST(CudaLossTest, RejectsBadOptionsAndMissingImages) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  DeviceLossOptions bad_lambda;
  bad_lambda.rgb_ssim_lambda = 1.5f;
  EXPECT_THROW(DeviceTrainingLoss{bad_lambda}, Error);
  DeviceLossOptions bad_weight;
  bad_weight.depth_weight = -1.0f;
  EXPECT_THROW(DeviceTrainingLoss{bad_weight}, Error);

  std::mt19937 rng(17);
  const LossImages images = RandomLossImages(8, 6, &rng);
  DeviceLossImages device(images);
  DeviceTrainingLoss loss;
  EXPECT_THROW(loss.Evaluate(0, 6, device.rendered_rgb.data(), nullptr, nullptr,
                             device.target_rgb.data(), nullptr, nullptr, nullptr, nullptr, nullptr),
               Error);
  // The depth term is on (a target is given) but there is no rendered depth.
  EXPECT_THROW(
      loss.Evaluate(8, 6, device.rendered_rgb.data(), nullptr, nullptr, device.target_rgb.data(),
                    device.target_depth.data(), nullptr, nullptr, nullptr, nullptr),
      Error);
}

}  // namespace
}  // namespace rgbds::cuda

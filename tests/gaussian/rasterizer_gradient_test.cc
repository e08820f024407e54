// The CPU rasterizer's backward pass against central finite differences of the double-precision
// reference renderer, for every parameter and each output (rgb, depth, alpha, semantic) under a
// random linear loss L = sum w * output.
//
// Error bound, per parameter kind (position x/y/z, log radius, opacity logit, sh_dc, sh_rest,
// semantic): |analytic - fd| <= 2e-3 |fd| + 1e-4 max_kind |fd| + 1e-6. The analytic gradient is
// summed in float over up to a few hundred pixels (relative error ~1e-5) and the finite
// difference (h = 1e-5 in double) has truncation error ~1e-9; the bound leaves room for float
// cancellation in position gradients, which sum pixels on both sides of a centre.
//
// Scenes are rejected (next seed) when a (Gaussian, pixel) pair lies within 2e-3 of a
// discontinuity of the rule (3-sigma cut, alpha = 1/255, the transmittance stop, the 0.99 clamp):
// there finite differences measure a jump, not a derivative.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "rasterizer_test_scenes.h"
#include "reference_renderer.h"

namespace rgbds::test {
namespace {

enum class Output { kRgb, kDepth, kAlpha, kSemantic };

const char* OutputName(Output output) {
  switch (output) {
    case Output::kRgb:
      return "rgb";
    case Output::kDepth:
      return "depth";
    case Output::kAlpha:
      return "alpha";
    case Output::kSemantic:
      return "semantic";
  }
  return "?";
}

struct LinearLoss {
  Output output;
  std::vector<float> weights;  // planar like the output

  double Evaluate(const ReferenceImages& images) const {
    const std::vector<double>* values = nullptr;
    switch (output) {
      case Output::kRgb:
        values = &images.rgb;
        break;
      case Output::kDepth:
        values = &images.depth;
        break;
      case Output::kAlpha:
        values = &images.alpha;
        break;
      case Output::kSemantic:
        values = &images.semantic;
        break;
    }
    double sum = 0.0;
    for (std::size_t i = 0; i < weights.size(); ++i) sum += weights[i] * (*values)[i];
    return sum;
  }
};

bool FarFromDiscontinuities(const ReferenceMargins& m, double margin) {
  return m.mahalanobis > margin && m.log_min_alpha > margin && m.max_alpha > margin &&
         m.log_stop > margin;
}

struct ParameterKind {
  const char* name;
  std::vector<double> ReferenceScene::*values;
  std::vector<float> GaussianGradients::*gradient;
};

const ParameterKind kKinds[] = {
    {"position_x", &ReferenceScene::position_x, &GaussianGradients::position_x},
    {"position_y", &ReferenceScene::position_y, &GaussianGradients::position_y},
    {"position_z", &ReferenceScene::position_z, &GaussianGradients::position_z},
    {"log_radius", &ReferenceScene::log_radius, &GaussianGradients::log_radius},
    {"opacity_logit", &ReferenceScene::opacity_logit, &GaussianGradients::opacity_logit},
    {"sh_dc", &ReferenceScene::sh_dc, &GaussianGradients::sh_dc},
    {"sh_rest", &ReferenceScene::sh_rest, &GaussianGradients::sh_rest},
    {"semantic", &ReferenceScene::semantic, &GaussianGradients::semantic},
};

// Finds a scene of `spec` far from the rule's discontinuities (trying seeds from `seed`), then
// checks every gradient for each output.
void CheckGradients(const SceneSpec& spec, std::uint32_t seed) {
  constexpr double kMargin = 2e-3;
  constexpr double kStep = 1e-5;
  TestScene scene = MakeScene(spec, seed);
  ReferenceMargins margins;
  int tries = 0;
  for (;; ++tries) {
    ASSERT_LT(tries, 500) << "no scene far enough from the discontinuities";
    scene = MakeScene(spec, seed + static_cast<std::uint32_t>(tries));
    RenderReference(ReferenceScene::FromModel(scene.model), scene.reference_view, &margins);
    if (FarFromDiscontinuities(margins, kMargin)) break;
  }
  SCOPED_TRACE("seed " + std::to_string(seed + static_cast<std::uint32_t>(tries)));
  const ReferenceScene base = ReferenceScene::FromModel(scene.model);
  auto rasterizer = MakeCpuRasterizer(scene.options);
  RenderOutput output;
  rasterizer->Forward(scene.model, scene.view, &output);
  const std::size_t plane = static_cast<std::size_t>(spec.width) * spec.height;
  std::mt19937 rng(seed * 7 + 1);
  std::uniform_real_distribution<float> weight(-1.0f, 1.0f);

  for (Output which : {Output::kRgb, Output::kDepth, Output::kAlpha, Output::kSemantic}) {
    SCOPED_TRACE(OutputName(which));
    const int channels = (which == Output::kRgb || which == Output::kSemantic) ? 3 : 1;
    LinearLoss loss{which, std::vector<float>(channels * plane)};
    for (float& w : loss.weights) w = weight(rng);
    RenderOutputGradients output_gradients;  // the other outputs stay empty (= zero)
    FloatImage& image = which == Output::kRgb     ? output_gradients.rgb
                        : which == Output::kDepth ? output_gradients.depth
                        : which == Output::kAlpha ? output_gradients.alpha
                                                  : output_gradients.semantic;
    image = FloatImage(spec.width, spec.height, channels);
    image.data = loss.weights;
    GaussianGradients gradients;
    gradients.ResetFor(scene.model);
    rasterizer->Backward(scene.model, scene.view, output, output_gradients, &gradients);

    for (const ParameterKind& kind : kKinds) {
      const std::vector<double>& values = base.*kind.values;
      const std::vector<float>& analytic = gradients.*kind.gradient;
      ASSERT_EQ(values.size(), analytic.size()) << kind.name;
      std::vector<double> numeric(values.size());
      for (std::size_t p = 0; p < values.size(); ++p) {
        ReferenceScene perturbed = base;
        (perturbed.*kind.values)[p] = values[p] + kStep;
        const double plus = loss.Evaluate(RenderReference(perturbed, scene.reference_view));
        (perturbed.*kind.values)[p] = values[p] - kStep;
        const double minus = loss.Evaluate(RenderReference(perturbed, scene.reference_view));
        numeric[p] = (plus - minus) / (2.0 * kStep);
      }
      double scale = 0.0;
      for (double g : numeric) scale = std::max(scale, std::abs(g));
      int failures = 0;
      for (std::size_t p = 0; p < values.size(); ++p) {
        const double bound = 2e-3 * std::abs(numeric[p]) + 1e-4 * scale + 1e-6;
        const double error = std::abs(analytic[p] - numeric[p]);
        if (error > bound && failures++ < 5) {
          ADD_FAILURE() << kind.name << "[" << p << "]: analytic " << analytic[p]
                        << ", finite difference " << numeric[p] << ", bound " << bound;
        }
      }
    }
  }
}

TEST(RasterizerGradient, SingleGaussianShDegree3) {
  SceneSpec spec;
  spec.gaussians = 1;
  spec.sh_degree = 3;
  spec.width = 24;
  spec.height = 18;
  spec.fx = 22;
  spec.fy = 27;
  spec.cx = 11.2;
  spec.cy = 7.9;
  spec.centre_spread = 0.6;
  spec.min_sigma_px = 2.0;
  CheckGradients(spec, 100);
}

TEST(RasterizerGradient, OverlappingGaussiansShDegree3) {
  SceneSpec spec;
  spec.gaussians = 12;
  spec.sh_degree = 3;
  spec.width = 24;
  spec.height = 18;
  spec.fx = 22;
  spec.fy = 27;
  spec.cx = 13.5;
  spec.cy = 8.2;
  spec.centre_spread = 0.7;
  spec.min_sigma_px = 1.5;
  CheckGradients(spec, 200);
}

TEST(RasterizerGradient, ManyGaussiansAcrossTilesShDegree0) {
  SceneSpec spec;
  spec.gaussians = 50;
  spec.width = 37;
  spec.height = 23;
  spec.fx = 35;
  spec.fy = 30;
  CheckGradients(spec, 300);
}

TEST(RasterizerGradient, TransmittanceStopShDegree1) {
  // Opaque (o up to 0.98, below the 0.99 clamp) wide Gaussians piled up: pixels stop after a few.
  SceneSpec spec;
  spec.gaussians = 16;
  spec.sh_degree = 1;
  spec.width = 20;
  spec.height = 17;
  spec.fx = 20;
  spec.fy = 24;
  spec.cx = 9.0;
  spec.cy = 8.5;
  spec.min_logit = 2.5;
  spec.max_logit = 3.9;
  spec.min_sigma_px = 5.0;
  spec.max_sigma_px = 9.0;
  spec.centre_spread = 0.4;
  CheckGradients(spec, 400);
}

TEST(RasterizerGradient, ClampedAlphaHasZeroGradientThroughAlpha) {
  // o up to 0.998: the centres of these Gaussians are clamped at alpha = 0.99.
  SceneSpec spec;
  spec.gaussians = 3;
  spec.width = 20;
  spec.height = 17;
  spec.fx = 20;
  spec.fy = 24;
  spec.cx = 9.0;
  spec.cy = 8.5;
  spec.min_logit = 5.0;
  spec.max_logit = 6.0;
  spec.min_sigma_px = 2.0;
  spec.max_sigma_px = 4.0;
  spec.centre_spread = 0.5;
  CheckGradients(spec, 500);
}

}  // namespace
}  // namespace rgbds::test

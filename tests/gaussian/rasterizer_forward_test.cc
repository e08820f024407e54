// The CPU rasterizer's forward pass against the brute-force double-precision reference, plus
// culling, determinism and the fast exponential.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "../../src/gaussian/rasterizer_math.h"
#include "../support/same_bits.h"
#include "rasterizer_test_scenes.h"
#include "reference_renderer.h"
#include "rgbds/core/error.h"

namespace rgbds::test {
namespace {

double MaxAbsDifference(const std::vector<float>& actual, const std::vector<double>& expected) {
  EXPECT_EQ(actual.size(), expected.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < actual.size() && i < expected.size(); ++i) {
    worst = std::max(worst, std::abs(static_cast<double>(actual[i]) - expected[i]));
  }
  return worst;
}

void ExpectMatchesReference(const TestScene& scene) {
  auto rasterizer = MakeCpuRasterizer(scene.options);
  RenderOutput output;
  rasterizer->Forward(scene.model, scene.view, &output);
  const ReferenceImages expected =
      RenderReference(ReferenceScene::FromModel(scene.model), scene.reference_view);
  // 1e-5 absolute on every output (depth is up to ~4 m: ~2.5e-6 relative).
  EXPECT_LT(MaxAbsDifference(output.rgb.data, expected.rgb), 1e-5);
  EXPECT_LT(MaxAbsDifference(output.depth.data, expected.depth), 1e-5);
  EXPECT_LT(MaxAbsDifference(output.alpha.data, expected.alpha), 1e-5);
  EXPECT_LT(MaxAbsDifference(output.semantic.data, expected.semantic), 1e-5);
  ASSERT_EQ(output.contributors.size(), expected.contributors.size());
  int mismatched = 0;
  for (std::size_t p = 0; p < expected.contributors.size(); ++p) {
    mismatched += static_cast<int>(output.contributors[p]) != expected.contributors[p];
  }
  EXPECT_EQ(mismatched, 0);
  // Something was drawn (the test would be vacuous otherwise).
  double coverage = 0.0;
  for (double a : expected.alpha) coverage += a;
  EXPECT_GT(coverage / static_cast<double>(expected.alpha.size()), 0.2);
}

struct ForwardCase {
  int gaussians, sh_degree, width, height;
};

class RasterizerForwardTest : public ::testing::TestWithParam<ForwardCase> {};

TEST_P(RasterizerForwardTest, MatchesBruteForceReference) {
  const ForwardCase c = GetParam();
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SceneSpec spec;
    spec.gaussians = c.gaussians;
    spec.sh_degree = c.sh_degree;
    spec.width = c.width;
    spec.height = c.height;
    spec.fx = 1.1 * c.width;
    spec.fy = 0.8 * c.width;
    spec.cx = 0.43 * c.width;
    spec.cy = 0.57 * c.height;
    ExpectMatchesReference(MakeScene(spec, seed));
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, RasterizerForwardTest,
                         ::testing::Values(ForwardCase{50, 0, 37, 23}, ForwardCase{300, 0, 37, 23},
                                           ForwardCase{150, 3, 37, 23}, ForwardCase{300, 3, 53, 41},
                                           ForwardCase{200, 1, 16, 16},
                                           ForwardCase{250, 2, 70, 33}));

TEST(RasterizerForward, LargerTilesMatchReference) {
  SceneSpec spec;
  spec.gaussians = 200;
  spec.sh_degree = 3;
  spec.width = 71;
  spec.height = 45;
  spec.fx = 60;
  spec.fy = 75;
  spec.cx = 40;
  spec.cy = 20;
  TestScene scene = MakeScene(spec, 11);
  scene.options.tile_size = 32;
  ExpectMatchesReference(scene);
}

TEST(RasterizerForward, TransmittanceStopMatchesReference) {
  // Many opaque, wide Gaussians piled up: most pixels stop early.
  SceneSpec spec;
  spec.gaussians = 120;
  spec.min_logit = 3.0;
  spec.max_logit = 6.0;
  spec.min_sigma_px = 4.0;
  spec.max_sigma_px = 9.0;
  const TestScene scene = MakeScene(spec, 5);
  ExpectMatchesReference(scene);
  auto rasterizer = MakeCpuRasterizer(scene.options);
  RenderOutput output;
  rasterizer->Forward(scene.model, scene.view, &output);
  int stopped = 0;  // pixels whose T stayed above 1e-4 only thanks to the stop rule
  for (float a : output.alpha.data) stopped += a > 0.999f;
  EXPECT_GT(stopped, 100);
}

TEST(RasterizerForward, CullsBehindNearAndBeyondFar) {
  SceneSpec spec;
  spec.gaussians = 60;
  TestScene scene = MakeScene(spec, 3);
  scene.options.far = 20.0f;
  // Move every Gaussian behind the camera, inside the near plane, or beyond far, keeping (u, v).
  const Pose T_world_cam = scene.view.T_cam_world.inverse();
  for (std::size_t i = 0; i < scene.model.size(); ++i) {
    const Eigen::Vector3d p_cam =
        scene.view.T_cam_world * Eigen::Vector3d(scene.model.position_x[i],
                                                 scene.model.position_y[i],
                                                 scene.model.position_z[i]);
    const double factors[3] = {-1.0, 0.004 / p_cam.z(), 25.0 / p_cam.z()};
    const Eigen::Vector3d moved = T_world_cam * (p_cam * factors[i % 3]);
    scene.model.position_x[i] = static_cast<float>(moved.x());
    scene.model.position_y[i] = static_cast<float>(moved.y());
    scene.model.position_z[i] = static_cast<float>(moved.z());
  }
  auto rasterizer = MakeCpuRasterizer(scene.options);
  RenderOutput output;
  rasterizer->Forward(scene.model, scene.view, &output);
  EXPECT_EQ(rasterizer->stats().visible_gaussians, 0u);
  for (float a : output.alpha.data) ASSERT_EQ(a, 0.0f);
  for (float d : output.depth.data) ASSERT_EQ(d, 0.0f);
  for (std::uint32_t n : output.contributors) ASSERT_EQ(n, 0u);
  for (int c = 0; c < 3; ++c) {
    for (int p = 0; p < spec.width * spec.height; ++p) {
      ASSERT_EQ(output.rgb.plane(c)[p], scene.options.background[c]);
    }
  }
  GaussianGradients gradients;
  gradients.ResetFor(scene.model);
  RenderOutputGradients output_gradients;
  output_gradients.rgb = FloatImage(spec.width, spec.height, 3, 1.0f);
  output_gradients.alpha = FloatImage(spec.width, spec.height, 1, 1.0f);
  rasterizer->Backward(scene.model, scene.view, output, output_gradients, &gradients);
  for (float g : gradients.position_x) ASSERT_EQ(g, 0.0f);
  for (float g : gradients.opacity_logit) ASSERT_EQ(g, 0.0f);
}

// Gaussians far smaller than a pixel (sigma down to 0.05 px, as on a coarse pyramid level) often
// fall between two pixel rows or columns and cover no pixel centre: they must be empty, not
// counted into a tile list that the binning then leaves unfilled (a past bug: stale tile entries,
// garbage and crashes).
TEST(RasterizerForward, SubPixelGaussiansBetweenPixelCentresMatchReference) {
  SceneSpec spec;
  spec.gaussians = 800;
  spec.min_sigma_px = 0.05;
  spec.max_sigma_px = 1.5;
  for (std::uint32_t seed : {21u, 22u, 23u}) {
    TestScene scene = MakeScene(spec, seed);
    ExpectMatchesReference(scene);
    auto rasterizer = MakeCpuRasterizer(scene.options);
    RenderOutput output;
    rasterizer->Forward(scene.model, scene.view, &output);
    RenderOutputGradients output_gradients;
    output_gradients.rgb = FloatImage(spec.width, spec.height, 3, 1.0f);
    GaussianGradients gradients;
    gradients.ResetFor(scene.model);
    rasterizer->Backward(scene.model, scene.view, output, output_gradients, &gradients);
    for (float g : gradients.sh_dc) ASSERT_TRUE(std::isfinite(g));
  }
}

TEST(RasterizerForward, TransparentGaussiansAreSkipped) {
  SceneSpec spec;
  spec.gaussians = 40;
  TestScene scene = MakeScene(spec, 9);
  for (float& logit : scene.model.opacity_logit) logit = -5.6f;  // o = 1/271 < 1/255
  auto rasterizer = MakeCpuRasterizer(scene.options);
  RenderOutput output;
  rasterizer->Forward(scene.model, scene.view, &output);
  for (float a : output.alpha.data) ASSERT_EQ(a, 0.0f);
}

// Two runs, and runs with other thread counts, give identical bits: tiles write disjoint pixels
// and gradients are summed per (Gaussian, band of tile rows) in a fixed order.
TEST(RasterizerDeterminism, RunsAndThreadCountsGiveIdenticalBits) {
  SceneSpec spec;
  spec.gaussians = 3000;
  spec.sh_degree = 3;
  spec.width = 160;
  spec.height = 120;
  spec.fx = 150;
  spec.fy = 140;
  spec.cx = 81;
  spec.cy = 58;
  TestScene scene = MakeScene(spec, 21);
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> weight(-1.0f, 1.0f);
  RenderOutputGradients output_gradients;
  output_gradients.rgb = FloatImage(spec.width, spec.height, 3);
  output_gradients.depth = FloatImage(spec.width, spec.height, 1);
  output_gradients.alpha = FloatImage(spec.width, spec.height, 1);
  output_gradients.semantic = FloatImage(spec.width, spec.height, 3);
  for (FloatImage* image : {&output_gradients.rgb, &output_gradients.depth, &output_gradients.alpha,
                            &output_gradients.semantic}) {
    for (float& w : image->data) w = weight(rng);
  }

  struct Run {
    RenderOutput output;
    GaussianGradients gradients;
  };
  auto run = [&](int threads, Run* result) {
    RasterizerOptions options = scene.options;
    options.threads = threads;
    auto rasterizer = MakeCpuRasterizer(options);
    rasterizer->Forward(scene.model, scene.view, &result->output);
    result->gradients.ResetFor(scene.model);
    rasterizer->Backward(scene.model, scene.view, result->output, output_gradients,
                         &result->gradients);
  };
  Run first, second, one_thread, three_threads;
  run(2, &first);
  run(2, &second);
  run(1, &one_thread);
  run(3, &three_threads);
  for (const Run* other : {&second, &one_thread, &three_threads}) {
    EXPECT_TRUE(test::SameBits(first.output.rgb.data, other->output.rgb.data));
    EXPECT_TRUE(test::SameBits(first.output.depth.data, other->output.depth.data));
    EXPECT_TRUE(test::SameBits(first.output.alpha.data, other->output.alpha.data));
    EXPECT_TRUE(test::SameBits(first.output.semantic.data, other->output.semantic.data));
    EXPECT_TRUE(test::SameBits(first.output.contributors, other->output.contributors));
    const GaussianGradients& a = first.gradients;
    const GaussianGradients& b = other->gradients;
    EXPECT_TRUE(test::SameBits(a.position_x, b.position_x));
    EXPECT_TRUE(test::SameBits(a.position_y, b.position_y));
    EXPECT_TRUE(test::SameBits(a.position_z, b.position_z));
    EXPECT_TRUE(test::SameBits(a.log_radius, b.log_radius));
    EXPECT_TRUE(test::SameBits(a.opacity_logit, b.opacity_logit));
    EXPECT_TRUE(test::SameBits(a.sh_dc, b.sh_dc));
    EXPECT_TRUE(test::SameBits(a.sh_rest, b.sh_rest));
    EXPECT_TRUE(test::SameBits(a.semantic, b.semantic));
  }
}

TEST(RasterizerMath, FastExpRelativeErrorBelow2p5e7) {
  double worst = 0.0;
  for (int k = 0; k <= 2'000'000; ++k) {
    const float x = -87.0f * static_cast<float>(k) / 2'000'000.0f;
    const double exact = std::exp(static_cast<double>(x));
    worst = std::max(worst, std::abs(raster::FastExp(x) - exact) / exact);
  }
  EXPECT_LT(worst, 2.5e-7);
}

TEST(RasterizerOptions, CheckRejectsBadValues) {
  RasterizerOptions options;
  EXPECT_NO_THROW(options.Check());
  options.tile_size = 8;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.far = options.near;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.threads = -1;
  EXPECT_THROW(options.Check(), Error);
}

TEST(RasterizerBackward, ReportsEachGaussiansContributionInPixels) {
  // Contributions (the blend weights T alpha summed over the pixels) against the reference's, on
  // scenes with occlusion and the transmittance stop; they sum to the alpha image.
  SceneSpec spec;
  spec.gaussians = 150;
  spec.max_logit = 5.0;  // opaque ones, so that some are hidden behind others
  for (std::uint32_t seed : {11u, 12u, 13u}) {
    TestScene scene = MakeScene(spec, seed);
    auto rasterizer = MakeCpuRasterizer(scene.options);
    RenderOutput output;
    rasterizer->Forward(scene.model, scene.view, &output);
    GaussianGradients gradients;
    gradients.ResetFor(scene.model);
    EXPECT_FALSE(gradients.has_contribution);
    rasterizer->Backward(scene.model, scene.view, output, {}, &gradients);
    ASSERT_TRUE(gradients.has_contribution);
    const ReferenceImages expected =
        RenderReference(ReferenceScene::FromModel(scene.model), scene.reference_view);
    double sum = 0.0, alpha = 0.0;
    int hidden = 0, drawn = 0;
    for (std::size_t i = 0; i < scene.model.size(); ++i) {
      EXPECT_NEAR(gradients.contribution[i], expected.weight[i], 1e-4 + 1e-5 * expected.weight[i])
          << "Gaussian " << i << ", seed " << seed;
      sum += gradients.contribution[i];
      hidden += expected.weight[i] < 0.01;
      drawn += expected.weight[i] > 1.0;
    }
    for (float a : output.alpha.data) alpha += a;
    EXPECT_NEAR(sum, alpha, 1e-3 * alpha);
    EXPECT_GT(hidden, 0) << "no faint Gaussian: the test would not cover them";
    EXPECT_GT(drawn, 10);
  }
}

TEST(RasterizerBackward, RequiresMatchingForward) {
  SceneSpec spec;
  TestScene scene = MakeScene(spec, 2);
  auto rasterizer = MakeCpuRasterizer(scene.options);
  GaussianGradients gradients;
  gradients.ResetFor(scene.model);
  RenderOutput output;
  EXPECT_THROW(rasterizer->Backward(scene.model, scene.view, output, {}, &gradients), Error);
  rasterizer->Forward(scene.model, scene.view, &output);
  RenderOutputGradients wrong;
  wrong.rgb = FloatImage(spec.width + 1, spec.height, 3);
  EXPECT_THROW(rasterizer->Backward(scene.model, scene.view, output, wrong, &gradients), Error);
}

}  // namespace
}  // namespace rgbds::test

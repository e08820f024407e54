// The engine end to end: rasterizer forward/backward, the tightly coupled loss and Adam recover a
// rendered target from noisy initial parameters.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/losses.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {
namespace {

double ImagePsnr(const FloatImage& a, const FloatImage& b) {
  double squared = 0.0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    const double difference = a.data[i] - b.data[i];
    squared += difference * difference;
  }
  return 10.0 * std::log10(a.data.size() / squared);
}

// Gaussians on a slanted wall 1.5-2.5 m in front of the camera, covering the view.
GaussianModel MakeScene(std::mt19937& random) {
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  GaussianModel model(0);
  const std::size_t count = 400;
  model.Append(count);
  for (std::size_t i = 0; i < count; ++i) {
    const float x = -1.0f + 2.0f * unit(random);
    const float y = -0.75f + 1.5f * unit(random);
    model.position_x[i] = x;
    model.position_y[i] = y;
    model.position_z[i] = 2.0f + 0.3f * x + 0.2f * unit(random);
    model.log_radius[i] = std::log(0.04f + 0.06f * unit(random));
    model.opacity_logit[i] = 1.0f + 2.0f * unit(random);
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = (unit(random) - 0.5f) / kShC0;
      model.semantic[3 * i + c] = x > 0.0f ? (c == 0 ? 0.9f : 0.1f) : (c == 2 ? 0.9f : 0.1f);
    }
  }
  return model;
}

TEST(Fitting, RecoversARenderedTargetFromNoisyParameters) {
  std::mt19937 random(17);
  const GaussianModel target_model = MakeScene(random);
  RenderView view;
  view.camera = PinholeCamera(96, 72, 80.0, 82.0, 47.0, 36.5);

  std::unique_ptr<Rasterizer> rasterizer = MakeCpuRasterizer();
  RenderOutput target;
  rasterizer->Forward(target_model, view, &target);

  // Noisy start: positions off by ~2 cm, radii by ~20 %, colours and semantics scrambled.
  GaussianModel model = target_model;
  std::normal_distribution<float> noise(0.0f, 1.0f);
  for (std::size_t i = 0; i < model.size(); ++i) {
    model.position_x[i] += 0.02f * noise(random);
    model.position_y[i] += 0.02f * noise(random);
    model.position_z[i] += 0.02f * noise(random);
    model.log_radius[i] += 0.2f * noise(random);
    model.opacity_logit[i] += 0.5f * noise(random);
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] += 0.8f * noise(random);
      model.semantic[3 * i + c] = 0.5f + 0.2f * noise(random);
    }
  }

  TrainingLoss loss;
  AdamOptions adam_options;
  adam_options.scene_extent = 2.0;
  AdamOptimizer adam(adam_options, model);
  RenderOutput rendered;
  RenderOutputGradients output_gradients;
  GaussianGradients gradients;

  rasterizer->Forward(model, view, &rendered);
  const double initial_psnr = ImagePsnr(rendered.rgb, target.rgb);
  const double initial_semantic_psnr = ImagePsnr(rendered.semantic, target.semantic);
  double first_loss = 0.0;
  double last_loss = 0.0;
  constexpr int kIterations = 300;
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    rasterizer->Forward(model, view, &rendered);
    const TrainingLossTerms terms =
        loss.Evaluate(rendered, target.rgb, target.depth, target.semantic, &output_gradients);
    if (iteration == 0) first_loss = terms.total;
    last_loss = terms.total;
    gradients.ResetFor(model);
    rasterizer->Backward(model, view, rendered, output_gradients, &gradients);
    adam.Step(&model, gradients);
  }
  rasterizer->Forward(model, view, &rendered);
  const double final_psnr = ImagePsnr(rendered.rgb, target.rgb);
  const double final_semantic_psnr = ImagePsnr(rendered.semantic, target.semantic);
  RecordProperty("initial_psnr", std::to_string(initial_psnr));
  RecordProperty("final_psnr", std::to_string(final_psnr));
  EXPECT_LT(last_loss, 0.25 * first_loss);
  EXPECT_GT(final_psnr, 30.0) << "initial " << initial_psnr;
  EXPECT_GT(final_psnr, initial_psnr + 10.0);
  EXPECT_GT(final_semantic_psnr, initial_semantic_psnr + 10.0);
}

}  // namespace
}  // namespace rgbds

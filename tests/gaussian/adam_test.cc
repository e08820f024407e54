#include "rgbds/gaussian/adam.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// Zero gradients shaped like `model` (written here so the test needs no rasterizer).
GaussianGradients ZeroGradients(const GaussianModel& model) {
  GaussianGradients gradients;
  const std::size_t n = model.size();
  gradients.position_x.assign(n, 0.0f);
  gradients.position_y.assign(n, 0.0f);
  gradients.position_z.assign(n, 0.0f);
  gradients.log_radius.assign(n, 0.0f);
  gradients.opacity_logit.assign(n, 0.0f);
  gradients.sh_dc.assign(3 * n, 0.0f);
  gradients.sh_rest.assign(model.sh_rest.size(), 0.0f);
  gradients.semantic.assign(3 * n, 0.0f);
  return gradients;
}

TEST(ExponentialLrScheduleTest, ValuesAtStartMiddleAndEnd) {
  const ExponentialLrSchedule schedule{1.6e-4, 1.6e-6, 30000};
  EXPECT_DOUBLE_EQ(schedule(0), 1.6e-4);
  // Half way in log space: the geometric mean sqrt(1.6e-4 * 1.6e-6) = 1.6e-5.
  EXPECT_NEAR(schedule(15000), 1.6e-5, 1e-18);
  EXPECT_NEAR(schedule(30000), 1.6e-6, 1e-19);
  EXPECT_NEAR(schedule(90000), 1.6e-6, 1e-19);  // held after max_steps
  EXPECT_NEAR(schedule(7500), 1.6e-4 * std::pow(0.01, 0.25), 1e-17);
}

TEST(ExponentialLrScheduleTest, RejectsNonPositiveRates) {
  EXPECT_THROW((ExponentialLrSchedule{0.0, 1e-6, 10}.Check()), Error);
  EXPECT_THROW((ExponentialLrSchedule{1e-4, 1e-6, 0}.Check()), Error);
}

TEST(AdamTest, FirstTwoStepsByHand) {
  GaussianModel model;
  model.Append(1);
  model.log_radius[0] = 0.25f;
  AdamOptions options;
  AdamOptimizer adam(options, model);
  GaussianGradients gradients = ZeroGradients(model);

  // Step 1: m = 0.1 g, v = 0.001 g^2; bias corrections 0.1 and 0.001 give m_hat = g,
  // sqrt(v_hat) = |g|, so the step is -lr g / (|g| + eps), i.e. -lr sign(g) up to eps.
  const double lr = options.log_radius_lr;
  const double eps = options.epsilon;
  const double g1 = 0.3;
  gradients.log_radius[0] = static_cast<float>(g1);
  adam.Step(&model, gradients);
  double expected = 0.25 - lr * g1 / (std::abs(g1) + eps);
  EXPECT_NEAR(model.log_radius[0], expected, 1e-7);
  EXPECT_EQ(adam.step(), 1);

  // Step 2 with g = -0.1, by PyTorch's formula in double precision.
  const double g2 = -0.1;
  gradients.log_radius[0] = static_cast<float>(g2);
  adam.Step(&model, gradients);
  const double m = 0.9 * (0.1 * g1) + 0.1 * g2;
  const double v = 0.999 * (0.001 * g1 * g1) + 0.001 * g2 * g2;
  const double bias1 = 1 - 0.9 * 0.9, bias2 = 1 - 0.999 * 0.999;
  expected -= lr / bias1 * m / (std::sqrt(v) / std::sqrt(bias2) + eps);
  EXPECT_NEAR(model.log_radius[0], expected, 1e-7);
  EXPECT_NEAR(adam.first_moment(AdamGroup::kLogRadius)[0], m, 1e-8);
  EXPECT_NEAR(adam.second_moment(AdamGroup::kLogRadius)[0], v, 1e-9);
  // Groups with zero gradient do not move (m = v = 0, 0 / eps = 0).
  EXPECT_EQ(model.opacity_logit[0], 0.0f);
}

TEST(AdamTest, PositionRateFollowsTheScheduleTimesTheExtent) {
  GaussianModel model;
  model.Append(1);
  AdamOptions options;
  options.scene_extent = 2.5;
  options.position = {1e-2, 1e-4, 4};
  AdamOptimizer adam(options, model);
  const GaussianGradients gradients = ZeroGradients(model);
  const double expected[] = {
      2.5e-2, 2.5e-2 * std::pow(0.01, 0.25), 2.5e-3, 2.5e-2 * std::pow(0.01, 0.75), 2.5e-4, 2.5e-4};
  for (double rate : expected) {
    EXPECT_NEAR(adam.LearningRate(AdamGroup::kPosition), rate, 1e-12);
    adam.Step(&model, gradients);
  }
  EXPECT_EQ(adam.LearningRate(AdamGroup::kOpacity), options.opacity_lr);

  // The first step moves x by -lr sign(g) with lr = extent * lr_init.
  GaussianModel fresh;
  fresh.Append(1);
  AdamOptimizer first(options, fresh);
  GaussianGradients push = ZeroGradients(fresh);
  push.position_x[0] = -4.0f;
  first.Step(&fresh, push);
  EXPECT_NEAR(fresh.position_x[0], 2.5e-2, 1e-9);
}

TEST(AdamTest, AppendAndCompactMoveTheMomentsWithTheParameters) {
  GaussianModel model(1);  // SH degree 1: sh_rest has 3 x 3 values per Gaussian
  model.Append(4);
  AdamOptimizer adam(AdamOptions{}, model);
  GaussianGradients gradients = ZeroGradients(model);
  for (std::size_t i = 0; i < 4; ++i) {
    gradients.position_y[i] = 1.0f + i;
    gradients.opacity_logit[i] = 10.0f + i;
    for (int k = 0; k < 9; ++k) gradients.sh_rest[9 * i + k] = 100.0f + 10 * i + k;
    for (int c = 0; c < 3; ++c) gradients.semantic[3 * i + c] = 1000.0f + 10 * i + c;
  }
  adam.Step(&model, gradients);

  model.Append(2);
  adam.Append(2);
  EXPECT_EQ(adam.size(), 6u);
  EXPECT_EQ(adam.first_moment(AdamGroup::kShRest).size(), 6u * 9);
  for (std::size_t i = 4; i < 6; ++i) {
    EXPECT_EQ(adam.first_moment(AdamGroup::kOpacity)[i], 0.0f);
    EXPECT_EQ(adam.second_moment(AdamGroup::kPosition, 1)[i], 0.0f);
  }

  // Keep Gaussians 1, 2 and 5 (an appended one): rows 0, 1, 2 of the moments are their rows.
  const std::vector<bool> keep = {false, true, true, false, false, true};
  model.Compact(keep);
  adam.Compact(keep);
  ASSERT_EQ(adam.size(), 3u);
  const std::size_t old_index[] = {1, 2, 5};
  for (std::size_t row = 0; row < 3; ++row) {
    const std::size_t i = old_index[row];
    const float scale = i < 4 ? 0.1f : 0.0f;  // first moment after one step: 0.1 g
    EXPECT_FLOAT_EQ(adam.first_moment(AdamGroup::kPosition, 1)[row], scale * (1.0f + i));
    EXPECT_FLOAT_EQ(adam.first_moment(AdamGroup::kOpacity)[row], scale * (10.0f + i));
    for (int k = 0; k < 9; ++k) {
      EXPECT_FLOAT_EQ(adam.first_moment(AdamGroup::kShRest)[9 * row + k],
                      scale * (100.0f + 10 * i + k));
    }
    for (int c = 0; c < 3; ++c) {
      EXPECT_FLOAT_EQ(adam.first_moment(AdamGroup::kSemantic)[3 * row + c],
                      scale * (1000.0f + 10 * i + c));
    }
  }
  adam.Step(&model, ZeroGradients(model));  // sizes agree again
  EXPECT_THROW(adam.Compact({true}), Error);
}

TEST(AdamTest, EmptyGradientArraySkipsItsGroup) {
  GaussianModel model;
  model.Append(2);
  AdamOptimizer adam(AdamOptions{}, model);
  GaussianGradients gradients = ZeroGradients(model);
  gradients.semantic.clear();
  gradients.sh_dc.assign(6, 1.0f);
  adam.Step(&model, gradients);
  EXPECT_EQ(model.semantic[0], 0.0f);
  EXPECT_NEAR(model.sh_dc[0], -AdamOptions{}.sh_dc_lr, 1e-9);

  adam.ZeroMoments(AdamGroup::kShDc);
  EXPECT_EQ(adam.first_moment(AdamGroup::kShDc)[0], 0.0f);
}

TEST(AdamTest, QuadraticConverges) {
  // f = sum_j (p_j - target_j)^2 over every parameter of three Gaussians.
  GaussianModel model(1);
  model.Append(3);
  AdamOptions options;
  options.position = {5e-2, 1e-4, 1500};
  options.log_radius_lr = options.opacity_lr = options.sh_dc_lr = options.sh_rest_lr =
      options.semantic_lr = 2e-2;
  AdamOptimizer adam(options, model);
  std::vector<std::vector<float>*> parameters = {
      &model.position_x,    &model.position_y, &model.position_z, &model.log_radius,
      &model.opacity_logit, &model.sh_dc,      &model.sh_rest,    &model.semantic};
  const auto target = [](std::size_t array, std::size_t i) {
    return 0.5f * std::sin(1.0f + 3.0f * array + 0.7f * i);
  };
  GaussianGradients gradients = ZeroGradients(model);
  std::vector<std::vector<float>*> gradient_arrays = {
      &gradients.position_x,    &gradients.position_y, &gradients.position_z, &gradients.log_radius,
      &gradients.opacity_logit, &gradients.sh_dc,      &gradients.sh_rest,    &gradients.semantic};
  for (int iteration = 0; iteration < 2000; ++iteration) {
    for (std::size_t a = 0; a < parameters.size(); ++a) {
      for (std::size_t i = 0; i < parameters[a]->size(); ++i) {
        (*gradient_arrays[a])[i] = 2.0f * ((*parameters[a])[i] - target(a, i));
      }
    }
    adam.Step(&model, gradients);
  }
  for (std::size_t a = 0; a < parameters.size(); ++a) {
    // Positions: the rate decays to 1e-4, so they settle tightly; the constant-rate groups
    // oscillate within about their rate around the minimum.
    const float tolerance = a < 3 ? 1e-3f : 2e-2f;
    for (std::size_t i = 0; i < parameters[a]->size(); ++i) {
      EXPECT_NEAR((*parameters[a])[i], target(a, i), tolerance) << "array " << a << " entry " << i;
    }
  }
}

// A model of `n` Gaussians at SH degree `degree` with distinct parameters, and gradients for
// step `t` (distinct per row and array, changing sign over the steps).
GaussianModel VariedModel(std::size_t n, int degree) {
  GaussianModel model(degree);
  model.Append(n);
  for (std::size_t i = 0; i < n; ++i) {
    model.position_x[i] = 0.1f * static_cast<float>(i);
    model.log_radius[i] = -3.0f + 0.01f * static_cast<float>(i);
  }
  return model;
}

void FillGradients(int t, GaussianGradients* gradients) {
  auto fill = [t](std::vector<float>& values, float scale) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      values[i] = scale * std::sin(0.37f * static_cast<float>(i) + 1.3f * static_cast<float>(t));
    }
  };
  fill(gradients->position_x, 1.0f);
  fill(gradients->position_y, 0.5f);
  fill(gradients->position_z, 2.0f);
  fill(gradients->log_radius, 0.3f);
  fill(gradients->opacity_logit, 0.7f);
  fill(gradients->sh_dc, 0.2f);
  fill(gradients->sh_rest, 0.05f);
  fill(gradients->semantic, 0.4f);
}

std::vector<std::uint32_t> AllRows(std::size_t n) {
  std::vector<std::uint32_t> rows(n);
  for (std::size_t i = 0; i < n; ++i) rows[i] = static_cast<std::uint32_t>(i);
  return rows;
}

// Where every row is stepped every time, StepRows is Step, bit for bit (appended rows included).
TEST(AdamTest, SparseStepOfEveryRowIsTheDenseStep) {
  for (int degree : {0, 2}) {
    GaussianModel dense_model = VariedModel(40000, degree);  // over the parallel thresholds
    GaussianModel sparse_model = dense_model;
    AdamOptions options;
    options.threads = 2;
    AdamOptimizer dense(options, dense_model), sparse(options, sparse_model);
    GaussianGradients gradients = ZeroGradients(dense_model);
    for (int t = 0; t < 12; ++t) {
      if (t == 5) {  // densify: new rows with zero moments on both
        dense_model.Append(100);
        sparse_model.Append(100);
        dense.Append(100);
        sparse.Append(100);
        gradients = ZeroGradients(dense_model);
      }
      FillGradients(t, &gradients);
      dense.Step(&dense_model, gradients);
      sparse.StepRows(&sparse_model, gradients, AllRows(sparse_model.size()));
    }
    EXPECT_EQ(dense.step(), sparse.step());
    EXPECT_EQ(dense_model.position_x, sparse_model.position_x) << "degree " << degree;
    EXPECT_EQ(dense_model.position_z, sparse_model.position_z);
    EXPECT_EQ(dense_model.log_radius, sparse_model.log_radius);
    EXPECT_EQ(dense_model.opacity_logit, sparse_model.opacity_logit);
    EXPECT_EQ(dense_model.sh_dc, sparse_model.sh_dc);
    EXPECT_EQ(dense_model.sh_rest, sparse_model.sh_rest);
    EXPECT_EQ(dense_model.semantic, sparse_model.semantic);
    EXPECT_EQ(dense.first_moment(AdamGroup::kShRest), sparse.first_moment(AdamGroup::kShRest));
    EXPECT_EQ(dense.second_moment(AdamGroup::kPosition, 1),
              sparse.second_moment(AdamGroup::kPosition, 1));
  }
}

// A row left out of k steps keeps its parameters while out; when stepped again, its moments are
// the dense optimiser's after k zero-gradient steps (to float rounding of b^k) and its step uses
// the global bias correction and position rate.
TEST(AdamTest, SkippedRowsKeepTheirParametersAndDecayTheirMomentsLazily) {
  GaussianModel dense_model = VariedModel(6, 0);
  GaussianModel sparse_model = dense_model;
  AdamOptions options;
  options.threads = 1;
  AdamOptimizer dense(options, dense_model), sparse(options, sparse_model);
  GaussianGradients gradients = ZeroGradients(dense_model);
  // Steps 1-3: every row. Steps 4-20: rows 0 and 1 only (rows 2-5 out of view, zero gradient
  // for the dense optimiser). Step 21: every row.
  const std::vector<std::uint32_t> every = AllRows(6), first_two = {0, 1};
  GaussianModel frozen;
  for (int t = 0; t < 21; ++t) {
    FillGradients(t, &gradients);
    const bool partial = t >= 3 && t < 20;
    if (partial) {
      for (std::size_t i = 2; i < 6; ++i) {
        gradients.position_x[i] = gradients.position_y[i] = gradients.position_z[i] = 0.0f;
        gradients.log_radius[i] = gradients.opacity_logit[i] = 0.0f;
        for (int c = 0; c < 3; ++c) gradients.sh_dc[3 * i + c] = gradients.semantic[3 * i + c] = 0;
      }
    }
    if (t == 3) frozen = sparse_model;
    dense.Step(&dense_model, gradients);
    sparse.StepRows(&sparse_model, gradients, partial ? first_two : every);
    if (t == 19) {
      // Rows 2-5 did not move in the sparse run, while the dense one moved them by momentum.
      for (std::size_t i = 2; i < 6; ++i) {
        EXPECT_EQ(sparse_model.log_radius[i], frozen.log_radius[i]);
        EXPECT_NE(dense_model.log_radius[i], frozen.log_radius[i]);
        EXPECT_EQ(sparse.moment_steps()[i], 3);
      }
      EXPECT_EQ(sparse.moment_steps()[0], 20);
    }
  }
  // Rows 0 and 1 were stepped every time: bit for bit the dense run.
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(sparse_model.position_x[i], dense_model.position_x[i]);
    EXPECT_EQ(sparse_model.log_radius[i], dense_model.log_radius[i]);
  }
  // Rows 2-5: the dense moments, to rounding.
  for (std::size_t i = 2; i < 6; ++i) {
    EXPECT_NEAR(sparse.first_moment(AdamGroup::kLogRadius)[i],
                dense.first_moment(AdamGroup::kLogRadius)[i],
                1e-6 * std::abs(dense.first_moment(AdamGroup::kLogRadius)[i]) + 1e-12);
    EXPECT_NEAR(sparse.second_moment(AdamGroup::kOpacity)[i],
                dense.second_moment(AdamGroup::kOpacity)[i],
                1e-6 * dense.second_moment(AdamGroup::kOpacity)[i] + 1e-15);
    EXPECT_EQ(sparse.moment_steps()[i], 21);
  }
  // The last step of a row by hand: global t = 21, its caught-up moments, lr of step 20.
  {
    GaussianModel model = VariedModel(6, 0);
    AdamOptimizer adam(options, model);
    GaussianGradients g = ZeroGradients(model);
    for (int t = 0; t < 3; ++t) {
      FillGradients(t, &g);
      adam.StepRows(&model, g, every);
    }
    const float m3 = adam.first_moment(AdamGroup::kLogRadius)[4];
    const float v3 = adam.second_moment(AdamGroup::kLogRadius)[4];
    const float before = model.log_radius[4];
    for (int t = 3; t < 20; ++t) adam.StepRows(&model, g, first_two);
    FillGradients(20, &g);
    adam.StepRows(&model, g, every);
    const double b1 = options.beta1, b2 = options.beta2, grad = g.log_radius[4];
    const double m = std::pow(b1, 18) * m3 + (1 - b1) * grad;
    const double v = std::pow(b2, 18) * v3 + (1 - b2) * grad * grad;
    const double expected = before - options.log_radius_lr / (1 - std::pow(b1, 21)) * m /
                                         (std::sqrt(v / (1 - std::pow(b2, 21))) + options.epsilon);
    EXPECT_NEAR(model.log_radius[4], expected, 1e-6);
  }
  // A dense step catches every lagging row up first.
  sparse.StepRows(&sparse_model, gradients, first_two);
  sparse.Step(&sparse_model, gradients);
  for (long long step : sparse.moment_steps()) EXPECT_EQ(step, sparse.step());
}

TEST(AdamTest, SparseStepChecksItsRowsAndRestoreItsMomentSteps) {
  GaussianModel model = VariedModel(4, 0);
  AdamOptimizer adam(AdamOptions{}, model);
  GaussianGradients gradients = ZeroGradients(model);
  EXPECT_THROW(adam.StepRows(&model, gradients, {1, 4}), Error);
  adam.StepRows(&model, gradients, {1, 3});
  std::array<std::vector<float>, 8> first, second;
  for (int s = 0; s < 8; ++s) {
    first[s].assign(s == 5 || s == 7 ? 12 : s == 6 ? 0 : 4, 0.0f);
    second[s] = first[s];
  }
  EXPECT_THROW(adam.Restore(3, first, second, {0, 1, 2}), Error);     // one short
  EXPECT_THROW(adam.Restore(3, first, second, {0, 1, 2, 4}), Error);  // beyond the step
  adam.Restore(3, first, second, {0, 1, 2, 3});
  EXPECT_EQ(adam.moment_steps(), (std::vector<long long>{0, 1, 2, 3}));
  adam.Restore(3, first, second);
  EXPECT_EQ(adam.moment_steps(), (std::vector<long long>{3, 3, 3, 3}));
}

TEST(AdamTest, RejectsBadOptionsAndSizes) {
  AdamOptions options;
  options.beta2 = 1.0;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.opacity_lr = -1.0;
  GaussianModel model;
  EXPECT_THROW(AdamOptimizer(options, model), Error);

  model.Append(2);
  AdamOptimizer adam(AdamOptions{}, model);
  GaussianGradients gradients = ZeroGradients(model);
  gradients.log_radius.resize(1);
  EXPECT_THROW(adam.Step(&model, gradients), Error);
  model.Append(1);  // optimiser not told
  EXPECT_THROW(adam.Step(&model, ZeroGradients(model)), Error);
}

}  // namespace
}  // namespace rgbds

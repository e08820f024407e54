#include "rgbds/gaussian/losses.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// Double-precision images of the references: [C, H, W] like FloatImage.
struct DoubleImage {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<double> data;

  double at(int c, int y, int x) const { return data[(c * height + y) * width + x]; }
};

DoubleImage ToDouble(const FloatImage& image) {
  DoubleImage result{image.width, image.height, image.channels, {}};
  result.data.assign(image.data.begin(), image.data.end());
  return result;
}

FloatImage RandomImage(int width, int height, int channels, std::mt19937* rng, float low = 0.0f,
                       float high = 1.0f) {
  std::uniform_real_distribution<float> value(low, high);
  FloatImage image(width, height, channels);
  for (float& v : image.data) v = value(*rng);
  return image;
}

// A target that resembles `rendered` (so SSIM is neither ~0 nor ~1) but never equals it.
FloatImage NoisyCopy(const FloatImage& rendered, std::mt19937* rng, float amplitude) {
  std::uniform_real_distribution<float> noise(-amplitude, amplitude);
  FloatImage target = rendered;
  for (float& v : target.data) {
    float delta = noise(*rng);
    if (std::abs(delta) < 0.01f) delta = delta < 0 ? -0.01f : 0.01f;  // keep |r - t| >= 0.01
    v += delta;
  }
  return target;
}

// The 11x11 window written out directly: w(dy, dx) = exp(-(dx^2 + dy^2) / (2 1.5^2)), normalised
// over the full 121 taps.
std::vector<double> Window2d() {
  std::vector<double> window(121);
  double total = 0.0;
  for (int dy = -5; dy <= 5; ++dy) {
    for (int dx = -5; dx <= 5; ++dx) {
      const double w = std::exp(-(dx * dx + dy * dy) / (2.0 * 1.5 * 1.5));
      window[(dy + 5) * 11 + dx + 5] = w;
      total += w;
    }
  }
  for (double& w : window) w /= total;
  return window;
}

// Mean SSIM by direct zero-padded 11x11 loops in double precision (3DGS's conv2d(padding=5)).
double ReferenceSsim(const DoubleImage& x, const DoubleImage& y) {
  static const std::vector<double> window = Window2d();
  const double c1 = 0.01 * 0.01;
  const double c2 = 0.03 * 0.03;
  double sum = 0.0;
  for (int c = 0; c < x.channels; ++c) {
    for (int py = 0; py < x.height; ++py) {
      for (int px = 0; px < x.width; ++px) {
        double mx = 0, my = 0, exx = 0, eyy = 0, exy = 0;
        for (int dy = -5; dy <= 5; ++dy) {
          for (int dx = -5; dx <= 5; ++dx) {
            const int qy = py + dy;
            const int qx = px + dx;
            if (qy < 0 || qy >= x.height || qx < 0 || qx >= x.width) continue;  // zero padding
            const double w = window[(dy + 5) * 11 + dx + 5];
            const double xv = x.at(c, qy, qx);
            const double yv = y.at(c, qy, qx);
            mx += w * xv;
            my += w * yv;
            exx += w * xv * xv;
            eyy += w * yv * yv;
            exy += w * xv * yv;
          }
        }
        const double var_x = exx - mx * mx;
        const double var_y = eyy - my * my;
        const double cov = exy - mx * my;
        sum +=
            (2 * mx * my + c1) * (2 * cov + c2) / ((mx * mx + my * my + c1) * (var_x + var_y + c2));
      }
    }
  }
  return sum / (static_cast<double>(x.channels) * x.height * x.width);
}

double ReferenceL1(const DoubleImage& x, const DoubleImage& y) {
  double sum = 0.0;
  for (std::size_t i = 0; i < x.data.size(); ++i) sum += std::abs(x.data[i] - y.data[i]);
  return sum / x.data.size();
}

double ReferenceDepthL1(const DoubleImage& x, const DoubleImage& y) {
  double sum = 0.0;
  int valid = 0;
  for (std::size_t i = 0; i < x.data.size(); ++i) {
    if (!(std::isfinite(y.data[i]) && y.data[i] > 0)) continue;
    sum += std::abs(x.data[i] - y.data[i]);
    ++valid;
  }
  return valid > 0 ? sum / valid : 0.0;
}

// Central differences (step h) of `function` at every element of `point`.
std::vector<double> FiniteDifferences(const std::function<double(const DoubleImage&)>& function,
                                      DoubleImage point, double h) {
  std::vector<double> gradient(point.data.size());
  for (std::size_t i = 0; i < point.data.size(); ++i) {
    const double original = point.data[i];
    point.data[i] = original + h;
    const double plus = function(point);
    point.data[i] = original - h;
    const double minus = function(point);
    point.data[i] = original;
    gradient[i] = (plus - minus) / (2 * h);
  }
  return gradient;
}

// max_i |analytic_i - reference_i| / max_i |reference_i|: the error relative to the gradient's
// scale (individual entries can be ~0, where a per-entry relative error means nothing).
double RelativeMaxError(const FloatImage& analytic, const std::vector<double>& reference) {
  double max_error = 0.0;
  double max_reference = 0.0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    max_error = std::max(max_error, std::abs(analytic.data[i] - reference[i]));
    max_reference = std::max(max_reference, std::abs(reference[i]));
  }
  return max_error / max_reference;
}

TEST(SsimTest, IdenticalImagesGiveOneAndZeroGradient) {
  std::mt19937 rng(1);
  const FloatImage image = RandomImage(24, 20, 3, &rng);
  SsimEvaluator ssim;
  FloatImage gradient(24, 20, 3);
  EXPECT_DOUBLE_EQ(ssim.Evaluate(image, image, 1.0f, &gradient), 1.0);
  // SSIM is at its maximum: every partial derivative cancels.
  for (float g : gradient.data) EXPECT_NEAR(g, 0.0f, 1e-6f);
}

TEST(SsimTest, ConstantImagesMatchClosedForm) {
  // x = a, y = b everywhere: with W(p) the window mass inside the image at p, m_x = a W,
  // var_x = a^2 W (1 - W), cov = a b W (1 - W), so S(p) has a closed form in W(p) alone; W(p)
  // comes from direct zero-padded 11x11 loops. 9 x 14 is narrower than the window.
  const int width = 9, height = 14;
  const double a[2] = {0.3, 0.9}, b[2] = {0.7, 0.85};
  FloatImage x(width, height, 2), y(width, height, 2);
  for (int c = 0; c < 2; ++c) {
    std::fill(x.plane(c), x.plane(c) + x.plane_size(), static_cast<float>(a[c]));
    std::fill(y.plane(c), y.plane(c) + y.plane_size(), static_cast<float>(b[c]));
  }
  const std::vector<double> window = Window2d();
  const double c1 = 1e-4, c2 = 9e-4;
  double expected = 0.0;
  for (int c = 0; c < 2; ++c) {
    for (int py = 0; py < height; ++py) {
      for (int px = 0; px < width; ++px) {
        double mass = 0.0;
        for (int dy = -5; dy <= 5; ++dy) {
          for (int dx = -5; dx <= 5; ++dx) {
            if (py + dy >= 0 && py + dy < height && px + dx >= 0 && px + dx < width) {
              mass += window[(dy + 5) * 11 + dx + 5];
            }
          }
        }
        const double spread = mass * (1.0 - mass);
        const double s = (2 * a[c] * b[c] * mass * mass + c1) * (2 * a[c] * b[c] * spread + c2) /
                         (((a[c] * a[c] + b[c] * b[c]) * mass * mass + c1) *
                          ((a[c] * a[c] + b[c] * b[c]) * spread + c2));
        expected += s;
      }
    }
  }
  expected /= 2.0 * width * height;
  SsimEvaluator ssim;
  EXPECT_NEAR(ssim.Evaluate(x, y), expected, 2e-5);
}

TEST(SsimTest, MatchesDirectDoubleReference) {
  std::mt19937 rng(2);
  for (const auto& [width, height] : {std::pair{13, 17}, std::pair{40, 33}, std::pair{3, 2}}) {
    const FloatImage x = RandomImage(width, height, 3, &rng);
    const FloatImage y = NoisyCopy(x, &rng, 0.2f);
    SsimEvaluator ssim;
    EXPECT_NEAR(ssim.Evaluate(x, y), ReferenceSsim(ToDouble(x), ToDouble(y)), 1e-5)
        << width << "x" << height;
  }
}

TEST(SsimTest, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  // 13 x 17: the window spans the image in one direction and not the other; 4 x 3 is smaller
  // than the radius everywhere.
  for (const auto& [width, height] : {std::pair{13, 17}, std::pair{4, 3}}) {
    const FloatImage x = RandomImage(width, height, 3, &rng);
    const FloatImage y = NoisyCopy(x, &rng, 0.3f);
    SsimEvaluator ssim(2);
    FloatImage gradient(width, height, 3);
    const float weight = 2.5f;  // the weight must scale the gradient
    ssim.Evaluate(x, y, weight, &gradient);
    const DoubleImage target = ToDouble(y);
    std::vector<double> reference = FiniteDifferences(
        [&](const DoubleImage& point) { return ReferenceSsim(point, target); }, ToDouble(x), 1e-5);
    for (double& g : reference) g *= weight;
    // Float filtering against double differences (truncation error ~h^2 ~ 1e-10): measured
    // ~5e-7 of the gradient's largest entry, bound 1e-5.
    EXPECT_LT(RelativeMaxError(gradient, reference), 1e-5) << width << "x" << height;
  }
}

TEST(SsimTest, BandsOfAnyThreadCountGiveTheSameResult) {
  // Each thread recomputes the rows of context around its band: the value and gradient must not
  // depend on where the bands split (33 rows over 1, 2, 3 and 7 threads).
  std::mt19937 rng(10);
  const FloatImage x = RandomImage(40, 33, 3, &rng);
  const FloatImage y = NoisyCopy(x, &rng, 0.2f);
  FloatImage reference(40, 33, 3);
  const double reference_value = SsimEvaluator(1).Evaluate(x, y, 1.0f, &reference);
  for (int threads : {2, 3, 7}) {
    SsimEvaluator ssim(threads);
    FloatImage gradient(40, 33, 3);
    EXPECT_NEAR(ssim.Evaluate(x, y, 1.0f, &gradient), reference_value, 1e-9) << threads;
    // Same arithmetic per pixel, whichever thread computes it.
    EXPECT_EQ(gradient.data, reference.data) << threads;
  }
}

TEST(SsimTest, AddsIntoGradientWithoutReallocating) {
  std::mt19937 rng(4);
  const FloatImage x = RandomImage(32, 24, 3, &rng);
  const FloatImage y = NoisyCopy(x, &rng, 0.2f);
  SsimEvaluator ssim;
  FloatImage once(32, 24, 3), twice(32, 24, 3);
  ssim.Evaluate(x, y, 1.0f, &once);
  const float* buffer = twice.data.data();
  ssim.Evaluate(x, y, 1.0f, &twice);
  ssim.Evaluate(x, y, 1.0f, &twice);
  EXPECT_EQ(twice.data.data(), buffer);
  for (std::size_t i = 0; i < once.data.size(); ++i) {
    EXPECT_NEAR(twice.data[i], 2.0f * once.data[i], 1e-6f * (1.0f + std::abs(once.data[i])));
  }
}

TEST(SsimTest, RejectsMismatchedShapes) {
  SsimEvaluator ssim;
  FloatImage x(8, 8, 3), y(8, 7, 3), gradient(8, 8, 1);
  EXPECT_THROW(ssim.Evaluate(x, y), Error);
  EXPECT_THROW(ssim.Evaluate(x, x, 1.0f, &gradient), Error);
}

TEST(L1LossTest, ValueAndGradientMatchFiniteDifferences) {
  std::mt19937 rng(5);
  const FloatImage x = RandomImage(13, 17, 3, &rng);
  const FloatImage y = NoisyCopy(x, &rng, 0.3f);
  FloatImage gradient(13, 17, 3);
  const double loss = L1Loss(x, y, 0.8f, &gradient);
  EXPECT_NEAR(loss, ReferenceL1(ToDouble(x), ToDouble(y)), 1e-6);
  const DoubleImage target = ToDouble(y);
  std::vector<double> reference = FiniteDifferences(
      [&](const DoubleImage& point) { return ReferenceL1(point, target); }, ToDouble(x), 1e-5);
  for (double& g : reference) g *= 0.8;
  // |r - t| >= 0.01 > h, so the differences see one linear piece: exact up to rounding.
  EXPECT_LT(RelativeMaxError(gradient, reference), 1e-6);
}

TEST(L1LossTest, SubgradientIsZeroAtEquality) {
  FloatImage x(2, 1, 1), y(2, 1, 1), gradient(2, 1, 1);
  x.data = {0.5f, 0.25f};
  y.data = {0.5f, 0.75f};
  EXPECT_DOUBLE_EQ(L1Loss(x, y, 1.0f, &gradient), 0.25);
  EXPECT_EQ(gradient.data[0], 0.0f);
  EXPECT_EQ(gradient.data[1], -0.5f);  // sign(0.25 - 0.75) / 2 elements
}

TEST(DepthL1LossTest, MasksInvalidTargets) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  FloatImage rendered(6, 1, 1), target(6, 1, 1), gradient(6, 1, 1);
  rendered.data = {1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f};
  target.data = {1.5f, 0.0f, 2.0f, -1.0f, nan, inf};
  const DepthLossResult result = DepthL1Loss(rendered, target, 2.0f, &gradient);
  EXPECT_EQ(result.valid_count, 2u);
  EXPECT_DOUBLE_EQ(result.loss, (0.5 + 1.0) / 2.0);
  const std::vector<float> expected = {-1.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f};  // 2 sign / 2
  EXPECT_EQ(gradient.data, expected);
}

TEST(DepthL1LossTest, NoValidPixelGivesZero) {
  FloatImage rendered(3, 1, 1, 1.0f), target(3, 1, 1, 0.0f), gradient(3, 1, 1);
  const DepthLossResult result = DepthL1Loss(rendered, target, 1.0f, &gradient);
  EXPECT_EQ(result.valid_count, 0u);
  EXPECT_EQ(result.loss, 0.0);
  for (float g : gradient.data) EXPECT_EQ(g, 0.0f);
}

TEST(DepthL1LossTest, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(6);
  const FloatImage x = RandomImage(13, 17, 1, &rng, 0.5f, 4.0f);
  FloatImage y = NoisyCopy(x, &rng, 0.5f);
  for (std::size_t i = 0; i < y.data.size(); i += 5) y.data[i] = 0.0f;  // holes
  FloatImage gradient(13, 17, 1);
  const DepthLossResult result = DepthL1Loss(x, y, 1.0f, &gradient);
  EXPECT_NEAR(result.loss, ReferenceDepthL1(ToDouble(x), ToDouble(y)), 1e-6);
  const DoubleImage target = ToDouble(y);
  const std::vector<double> reference = FiniteDifferences(
      [&](const DoubleImage& point) { return ReferenceDepthL1(point, target); }, ToDouble(x), 1e-5);
  EXPECT_LT(RelativeMaxError(gradient, reference), 1e-6);
}

struct TrainingImages {
  RenderOutput rendered;
  FloatImage target_rgb, target_depth, target_semantic;
};

TrainingImages RandomTrainingImages(int width, int height, std::mt19937* rng) {
  TrainingImages images;
  images.rendered.rgb = RandomImage(width, height, 3, rng);
  images.rendered.depth = RandomImage(width, height, 1, rng, 0.5f, 3.0f);
  images.rendered.semantic = RandomImage(width, height, 3, rng);
  images.target_rgb = NoisyCopy(images.rendered.rgb, rng, 0.3f);
  images.target_depth = NoisyCopy(images.rendered.depth, rng, 0.4f);
  for (std::size_t i = 0; i < images.target_depth.data.size(); i += 7) {
    images.target_depth.data[i] = 0.0f;
  }
  images.target_semantic = NoisyCopy(images.rendered.semantic, rng, 0.3f);
  return images;
}

TEST(TrainingLossTest, TermsAndGradientsMatchFiniteDifferences) {
  std::mt19937 rng(7);
  const int width = 11, height = 13;
  const TrainingImages images = RandomTrainingImages(width, height, &rng);
  TrainingLossOptions options;
  options.depth_weight = 0.7f;
  options.semantic_weight = 1.3f;
  TrainingLoss loss(options);
  RenderOutputGradients gradients;
  const TrainingLossTerms terms = loss.Evaluate(
      images.rendered, images.target_rgb, images.target_depth, images.target_semantic, &gradients);
  EXPECT_TRUE(gradients.alpha.empty());

  const DoubleImage target_rgb = ToDouble(images.target_rgb);
  const DoubleImage target_depth = ToDouble(images.target_depth);
  const DoubleImage target_semantic = ToDouble(images.target_semantic);
  // The architecture's loss written out in double precision.
  const auto total = [&](const DoubleImage& rgb, const DoubleImage& depth,
                         const DoubleImage& semantic) {
    const double l_rgb =
        0.8 * ReferenceL1(rgb, target_rgb) + 0.2 * (1 - ReferenceSsim(rgb, target_rgb));
    const double l_depth = ReferenceDepthL1(depth, target_depth);
    const double l_sem = 0.8 * ReferenceL1(semantic, target_semantic) +
                         0.2 * (1 - ReferenceSsim(semantic, target_semantic));
    return l_rgb + 0.7 * l_depth + 1.3 * l_sem;
  };
  const DoubleImage rgb = ToDouble(images.rendered.rgb);
  const DoubleImage depth = ToDouble(images.rendered.depth);
  const DoubleImage semantic = ToDouble(images.rendered.semantic);
  EXPECT_NEAR(terms.total, total(rgb, depth, semantic), 1e-5);
  EXPECT_NEAR(terms.rgb_ssim, ReferenceSsim(rgb, target_rgb), 1e-5);
  EXPECT_NEAR(terms.depth, ReferenceDepthL1(depth, target_depth), 1e-6);
  EXPECT_EQ(terms.depth_valid_count,
            static_cast<std::size_t>(width * height - (width * height + 6) / 7));

  const double h = 1e-5;
  const auto rgb_reference = FiniteDifferences(
      [&](const DoubleImage& point) { return total(point, depth, semantic); }, rgb, h);
  const auto depth_reference = FiniteDifferences(
      [&](const DoubleImage& point) { return total(rgb, point, semantic); }, depth, h);
  const auto semantic_reference = FiniteDifferences(
      [&](const DoubleImage& point) { return total(rgb, depth, point); }, semantic, h);
  // Bounds relative to each gradient's largest entry: colour terms with float SSIM 1e-5
  // (measured ~2e-7), depth L1 exact up to rounding 1e-6.
  EXPECT_LT(RelativeMaxError(gradients.rgb, rgb_reference), 1e-5);
  EXPECT_LT(RelativeMaxError(gradients.depth, depth_reference), 1e-6);
  EXPECT_LT(RelativeMaxError(gradients.semantic, semantic_reference), 1e-5);
}

// A mask (the pixels outside an undistorted image): what the rendered images hold there changes
// no term and no gradient, the gradients are zero there, and the L1 terms are the means over the
// valid pixels.
TEST(TrainingLossTest, MaskedPixelsTakeNoPartInTheLoss) {
  std::mt19937 rng(11);
  const int width = 16, height = 12;
  TrainingImages images = RandomTrainingImages(width, height, &rng);
  FloatImage mask(width, height, 1, 1.0f);
  std::size_t valid = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const bool outside = x + y < 5 || x > 13;  // a corner and a side
      mask.at(0, y, x) = outside ? 0.0f : 1.0f;
      valid += outside ? 0 : 1;
    }
  }
  TrainingLoss loss;
  RenderOutputGradients gradients;
  const TrainingLossTerms terms =
      loss.Evaluate(images.rendered, images.target_rgb, images.target_depth, images.target_semantic,
                    &gradients, mask);

  // The valid pixels' mean absolute colour difference.
  double l1 = 0.0;
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        if (mask.at(0, y, x) == 0.0f) continue;
        l1 += std::abs(double(images.rendered.rgb.at(c, y, x)) - images.target_rgb.at(c, y, x));
      }
    }
  }
  EXPECT_NEAR(terms.rgb_l1, l1 / (3.0 * valid), 1e-6);
  EXPECT_LT(terms.depth_valid_count, valid);  // the depth target's own holes, inside the mask only

  // Anything else outside the mask: the same terms and gradients, bit for bit.
  TrainingImages changed = images;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (mask.at(0, y, x) != 0.0f) continue;
      for (int c = 0; c < 3; ++c) {
        changed.rendered.rgb.at(c, y, x) = 1.0f - changed.rendered.rgb.at(c, y, x);
        changed.rendered.semantic.at(c, y, x) = 0.25f;
      }
      changed.rendered.depth.at(0, y, x) += 2.0f;
    }
  }
  RenderOutputGradients changed_gradients;
  const TrainingLossTerms changed_terms =
      loss.Evaluate(changed.rendered, changed.target_rgb, changed.target_depth,
                    changed.target_semantic, &changed_gradients, mask);
  EXPECT_EQ(changed_terms.total, terms.total);
  EXPECT_EQ(changed_terms.rgb_ssim, terms.rgb_ssim);
  EXPECT_EQ(changed_terms.depth, terms.depth);
  EXPECT_EQ(changed_terms.semantic, terms.semantic);
  EXPECT_EQ(changed_gradients.rgb.data, gradients.rgb.data);
  EXPECT_EQ(changed_gradients.depth.data, gradients.depth.data);
  EXPECT_EQ(changed_gradients.semantic.data, gradients.semantic.data);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (mask.at(0, y, x) != 0.0f) continue;
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(gradients.rgb.at(c, y, x), 0.0f);
        EXPECT_EQ(gradients.semantic.at(c, y, x), 0.0f);
      }
      EXPECT_EQ(gradients.depth.at(0, y, x), 0.0f);
    }
  }
  // And the mask matters: without it the outside pixels do take part.
  const TrainingLossTerms unmasked = loss.Evaluate(
      changed.rendered, changed.target_rgb, changed.target_depth, changed.target_semantic, nullptr);
  EXPECT_GT(std::abs(unmasked.total - terms.total), 1e-3);

  FloatImage wrong(width + 1, height, 1, 1.0f);
  EXPECT_THROW(loss.Evaluate(images.rendered, images.target_rgb, images.target_depth,
                             images.target_semantic, nullptr, wrong),
               Error);
}

TEST(TrainingLossTest, SwitchedOffTermsLeaveEmptyGradients) {
  std::mt19937 rng(8);
  TrainingImages images = RandomTrainingImages(16, 12, &rng);
  TrainingLossOptions options;
  options.use_depth = false;
  options.use_semantic = false;
  TrainingLoss loss(options);
  RenderOutputGradients gradients;
  const TrainingLossTerms terms =
      loss.Evaluate(images.rendered, images.target_rgb, FloatImage(), FloatImage(), &gradients);
  EXPECT_DOUBLE_EQ(terms.total, terms.rgb);
  EXPECT_EQ(terms.depth, 0.0);
  EXPECT_EQ(terms.semantic, 0.0);
  EXPECT_EQ(gradients.rgb.data.size(), 3u * 16 * 12);
  EXPECT_TRUE(gradients.depth.empty());
  EXPECT_TRUE(gradients.semantic.empty());

  // Reused buffers: a second call writes the same gradient into the same allocation.
  const std::vector<float> first = gradients.rgb.data;
  const float* buffer = gradients.rgb.data.data();
  loss.Evaluate(images.rendered, images.target_rgb, FloatImage(), FloatImage(), &gradients);
  EXPECT_EQ(gradients.rgb.data.data(), buffer);
  EXPECT_EQ(gradients.rgb.data, first);
}

TEST(TrainingLossTest, RejectsBadOptionsAndImages) {
  TrainingLossOptions options;
  options.rgb_ssim_lambda = 1.5f;
  EXPECT_THROW(options.Check(), Error);
  options = {};
  options.semantic_weight = -1.0f;
  EXPECT_THROW(TrainingLoss{options}, Error);

  std::mt19937 rng(9);
  TrainingImages images = RandomTrainingImages(8, 8, &rng);
  TrainingLoss loss;
  RenderOutputGradients gradients;
  EXPECT_THROW(loss.Evaluate(images.rendered, images.target_rgb, FloatImage(),
                             images.target_semantic, &gradients),
               Error);
}

}  // namespace
}  // namespace rgbds

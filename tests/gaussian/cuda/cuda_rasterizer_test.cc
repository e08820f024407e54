// The CUDA rasterizer against the CPU back-end on random scenes: the same images (to 1e-4) and the
// same parameter gradients (to a bound relative to each array's largest gradient), at small odd
// sizes, with SH degree 3, and at 1200x680 with many Gaussians (the sort and tile paths at scale).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "../rasterizer_test_scenes.h"
#include "cuda_test_support.h"
#include "rgbds/core/error.h"
#include "rgbds/gaussian/compute_device.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {
namespace {

struct ImageDifference {
  double max_abs = 0.0;
  std::size_t over = 0;  // elements beyond the tolerance
};

// |cuda - cpu| per element against tolerance * max(1, |cpu|) (depth is in metres, up to ~4).
ImageDifference Compare(const FloatImage& cuda, const FloatImage& cpu, double tolerance) {
  EXPECT_EQ(cuda.width, cpu.width);
  EXPECT_EQ(cuda.height, cpu.height);
  EXPECT_EQ(cuda.channels, cpu.channels);
  ImageDifference difference;
  if (cuda.data.size() != cpu.data.size()) {
    difference.over = cpu.data.size();
    return difference;
  }
  for (std::size_t k = 0; k < cpu.data.size(); ++k) {
    const double d = std::abs(static_cast<double>(cuda.data[k]) - cpu.data[k]);
    difference.max_abs = std::max(difference.max_abs, d);
    if (!(d <= tolerance * std::max(1.0, std::abs(static_cast<double>(cpu.data[k]))))) {
      ++difference.over;
    }
  }
  return difference;
}

void ExpectSameImages(const RenderOutput& cuda, const RenderOutput& cpu, const char* what) {
  constexpr double kTolerance = 1e-4;
  const struct {
    const char* name;
    const FloatImage& cuda_image;
    const FloatImage& cpu_image;
  } images[] = {{"rgb", cuda.rgb, cpu.rgb},
                {"depth", cuda.depth, cpu.depth},
                {"alpha", cuda.alpha, cpu.alpha},
                {"semantic", cuda.semantic, cpu.semantic}};
  for (const auto& image : images) {
    const ImageDifference d = Compare(image.cuda_image, image.cpu_image, kTolerance);
    EXPECT_EQ(d.over, 0u) << what << ": " << image.name << " differs beyond " << kTolerance
                          << " at " << d.over << " elements (largest " << d.max_abs << ")";
  }
  ASSERT_EQ(cuda.contributors.size(), cpu.contributors.size());
  std::size_t different = 0;
  for (std::size_t k = 0; k < cpu.contributors.size(); ++k) {
    different += cuda.contributors[k] != cpu.contributors[k] ? 1 : 0;
  }
  EXPECT_EQ(different, 0u) << what << ": composited Gaussian counts differ at " << different
                           << " pixels";
}

// Every gradient element within 2e-3 of the array's largest |CPU gradient| (plus 1e-7): the CUDA
// back-end sums the per-pixel terms with atomics in float, in another order than the CPU's band
// slots, so the sums agree to rounding of the largest terms, not element-wise to 1e-6.
void ExpectSameGradients(const GaussianGradients& cuda, const GaussianGradients& cpu,
                         const char* what) {
  const struct {
    const char* name;
    const std::vector<float>& cuda_values;
    const std::vector<float>& cpu_values;
  } arrays[] = {{"position_x", cuda.position_x, cpu.position_x},
                {"position_y", cuda.position_y, cpu.position_y},
                {"position_z", cuda.position_z, cpu.position_z},
                {"log_radius", cuda.log_radius, cpu.log_radius},
                {"opacity_logit", cuda.opacity_logit, cpu.opacity_logit},
                {"sh_dc", cuda.sh_dc, cpu.sh_dc},
                {"sh_rest", cuda.sh_rest, cpu.sh_rest},
                {"semantic", cuda.semantic, cpu.semantic}};
  constexpr double kRelative = 2e-3;
  for (const auto& array : arrays) {
    ASSERT_EQ(array.cuda_values.size(), array.cpu_values.size()) << array.name;
    double scale = 0.0;
    for (float value : array.cpu_values) scale = std::max(scale, std::abs(double{value}));
    const double bound = kRelative * scale + 1e-7;
    std::size_t over = 0;
    double largest = 0.0;
    for (std::size_t k = 0; k < array.cpu_values.size(); ++k) {
      const double d = std::abs(double{array.cuda_values[k]} - array.cpu_values[k]);
      largest = std::max(largest, d);
      over += d <= bound ? 0 : 1;
    }
    EXPECT_EQ(over, 0u) << what << ": d/d" << array.name << " differs beyond " << bound
                        << " (2e-3 of its largest " << scale << ") at " << over
                        << " elements, largest difference " << largest;
  }
}

// Random dL/d(outputs) of the scene's size (every output, alpha included).
RenderOutputGradients RandomOutputGradients(int width, int height, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> value(-1.0f, 1.0f);
  RenderOutputGradients gradients;
  gradients.rgb.Reset(width, height, 3);
  gradients.depth.Reset(width, height, 1);
  gradients.alpha.Reset(width, height, 1);
  gradients.semantic.Reset(width, height, 3);
  for (FloatImage* image :
       {&gradients.rgb, &gradients.depth, &gradients.alpha, &gradients.semantic}) {
    for (float& v : image->data) v = value(random);
  }
  return gradients;
}

void CompareOnScene(const test::SceneSpec& spec, std::uint32_t seed, const char* what) {
  const test::TestScene scene = test::MakeScene(spec, seed);
  std::unique_ptr<Rasterizer> cpu = MakeCpuRasterizer(scene.options);
  std::unique_ptr<Rasterizer> cuda = MakeCudaRasterizer(scene.options);
  RenderOutput cpu_out, cuda_out;
  cpu->Forward(scene.model, scene.view, &cpu_out);
  cuda->Forward(scene.model, scene.view, &cuda_out);
  ExpectSameImages(cuda_out, cpu_out, what);
  EXPECT_EQ(cuda->stats().gaussians, scene.model.size());

  const RenderOutputGradients output_gradients =
      RandomOutputGradients(spec.width, spec.height, seed + 1000);
  GaussianGradients cpu_gradients, cuda_gradients;
  cpu_gradients.ResetFor(scene.model);
  cuda_gradients.ResetFor(scene.model);
  cpu->Backward(scene.model, scene.view, cpu_out, output_gradients, &cpu_gradients);
  cuda->Backward(scene.model, scene.view, cuda_out, output_gradients, &cuda_gradients);
  ExpectSameGradients(cuda_gradients, cpu_gradients, what);
}

TEST(CudaRasterizer, MatchesTheCpuBackEndOnSmallRandomScenes) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    test::SceneSpec spec;
    spec.gaussians = 300;
    CompareOnScene(spec, seed, "37x23, degree 0");
  }
}

TEST(CudaRasterizer, MatchesTheCpuBackEndWithShDegree3) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  for (std::uint32_t seed = 11; seed <= 13; ++seed) {
    test::SceneSpec spec;
    spec.gaussians = 500;
    spec.sh_degree = 3;
    spec.width = 61;
    spec.height = 45;
    spec.fx = 60.0;
    spec.fy = 58.0;
    spec.cx = 30.2;
    spec.cy = 21.7;
    CompareOnScene(spec, seed, "61x45, degree 3");
  }
}

// Opaque, overlapping Gaussians: pixels stop early (the transmittance rule) and the alpha clamp at
// 0.99 is active, the two places where a back-end can easily disagree.
TEST(CudaRasterizer, MatchesTheCpuBackEndWhereOpaqueGaussiansStopPixels) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  test::SceneSpec spec;
  spec.gaussians = 2000;
  spec.min_logit = 4.0;
  spec.max_logit = 8.0;
  spec.min_sigma_px = 2.0;
  spec.max_sigma_px = 10.0;
  spec.width = 96;
  spec.height = 64;
  spec.fx = 90.0;
  spec.fy = 88.0;
  spec.cx = 47.5;
  spec.cy = 31.5;
  CompareOnScene(spec, 21, "96x64, opaque");
}

TEST(CudaRasterizer, MatchesTheCpuBackEndAt1200x680WithManyGaussians) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  test::SceneSpec spec;
  spec.gaussians = 100000;
  spec.width = 1200;
  spec.height = 680;
  spec.fx = 600.0;
  spec.fy = 600.0;
  spec.cx = 599.5;
  spec.cy = 339.5;
  spec.min_sigma_px = 0.5;
  spec.max_sigma_px = 12.0;
  CompareOnScene(spec, 31, "1200x680, 100k Gaussians");
}

TEST(CudaRasterizer, RendersTheBackgroundWithoutVisibleGaussians) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  test::SceneSpec spec;
  test::TestScene scene = test::MakeScene(spec, 3);
  std::unique_ptr<Rasterizer> cuda = MakeCudaRasterizer(scene.options);
  RenderOutput out;
  // Every Gaussian behind the camera: all culled.
  GaussianModel behind = scene.model;
  const Pose T_world_cam = scene.view.T_cam_world.inverse();
  for (std::size_t i = 0; i < behind.size(); ++i) {
    const Eigen::Vector3d p = T_world_cam * Eigen::Vector3d(0.1, 0.1, -1.0 - 0.001 * i);
    behind.position_x[i] = static_cast<float>(p.x());
    behind.position_y[i] = static_cast<float>(p.y());
    behind.position_z[i] = static_cast<float>(p.z());
  }
  const GaussianModel empty(0);
  for (const GaussianModel* model : {static_cast<const GaussianModel*>(&behind), &empty}) {
    cuda->Forward(*model, scene.view, &out);
    ASSERT_EQ(out.rgb.data.size(), static_cast<std::size_t>(3 * spec.width * spec.height));
    for (int c = 0; c < 3; ++c) {
      for (std::size_t p = 0; p < out.rgb.plane_size(); ++p) {
        ASSERT_EQ(out.rgb.plane(c)[p], spec.background[c]);
      }
    }
    for (float a : out.alpha.data) ASSERT_EQ(a, 0.0f);
    for (float d : out.depth.data) ASSERT_EQ(d, 0.0f);
    EXPECT_EQ(cuda->stats().tile_pairs, 0u);
  }
  // The backward of an empty frame adds nothing.
  GaussianGradients gradients;
  gradients.ResetFor(behind);
  cuda->Forward(behind, scene.view, &out);
  cuda->Backward(behind, scene.view, out, RandomOutputGradients(spec.width, spec.height, 4),
                 &gradients);
  for (float g : gradients.position_x) ASSERT_EQ(g, 0.0f);
  for (float g : gradients.opacity_logit) ASSERT_EQ(g, 0.0f);
}

TEST(CudaRasterizer, BackwardAddsIntoTheGradientsAndChecksItsInputs) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  test::SceneSpec spec;
  const test::TestScene scene = test::MakeScene(spec, 5);
  std::unique_ptr<Rasterizer> cuda = MakeCudaRasterizer(scene.options);
  RenderOutput out;
  GaussianGradients gradients;
  gradients.ResetFor(scene.model);
  // Before any Forward() of this model.
  EXPECT_THROW(cuda->Backward(scene.model, scene.view, out, {}, &gradients), Error);
  cuda->Forward(scene.model, scene.view, &out);
  RenderOutputGradients wrong;
  wrong.rgb.Reset(spec.width + 1, spec.height, 3);
  EXPECT_THROW(cuda->Backward(scene.model, scene.view, out, wrong, &gradients), Error);
  // Gradients sized for another model: refused before anything is added.
  GaussianGradients missized;
  missized.ResetFor(scene.model);
  missized.sh_dc.pop_back();
  EXPECT_THROW(cuda->Backward(scene.model, scene.view, out, {}, &missized), Error);
  for (float g : missized.position_x) ASSERT_EQ(g, 0.0f);

  const RenderOutputGradients output_gradients = RandomOutputGradients(spec.width, spec.height, 9);
  cuda->Backward(scene.model, scene.view, out, output_gradients, &gradients);
  const GaussianGradients once = gradients;
  cuda->Backward(scene.model, scene.view, out, output_gradients, &gradients);
  double largest = 0.0;
  for (std::size_t k = 0; k < once.position_x.size(); ++k) {
    largest = std::max(largest, std::abs(double{once.position_x[k]}));
    EXPECT_NEAR(gradients.position_x[k], 2.0f * once.position_x[k],
                1e-5 * std::abs(once.position_x[k]) + 1e-9);
  }
  EXPECT_GT(largest, 0.0) << "the scene should have position gradients";
}

TEST(CudaRasterizer, AutoPicksCudaWhereADeviceIsPresent) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  EXPECT_EQ(ResolveComputeDevice(ComputeDevice::kAuto), ComputeDevice::kCuda);
  EXPECT_FALSE(CudaDeviceDescription().empty());
}

// Without a device the CUDA back-end is refused with its reason (runs where the others skip).
TEST(CudaRasterizer, IsRefusedWithAReasonWithoutADevice) {
  if (CudaDeviceCount() > 0) GTEST_SKIP() << "a CUDA device is present";
  EXPECT_EQ(ResolveComputeDevice(ComputeDevice::kAuto), ComputeDevice::kCpu);
  try {
    MakeCudaRasterizer();
    ADD_FAILURE() << "MakeCudaRasterizer succeeded without a device";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("no usable CUDA device"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace rgbds

// Choosing the compute device: names, auto, and the refusal of CUDA where it cannot be used (these
// run everywhere; the CUDA back-end's own tests are in tests/gaussian/cuda/).
#include "rgbds/gaussian/compute_device.h"

#include <gtest/gtest.h>

#include <string>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {
namespace {

TEST(ComputeDevice, ParsesItsNamesAndRefusesOthers) {
  EXPECT_EQ(ParseComputeDevice("auto"), ComputeDevice::kAuto);
  EXPECT_EQ(ParseComputeDevice("cpu"), ComputeDevice::kCpu);
  EXPECT_EQ(ParseComputeDevice("cuda"), ComputeDevice::kCuda);
  for (const ComputeDevice device :
       {ComputeDevice::kAuto, ComputeDevice::kCpu, ComputeDevice::kCuda}) {
    EXPECT_EQ(ParseComputeDevice(ComputeDeviceName(device)), device);
  }
  try {
    ParseComputeDevice("gpu");
    ADD_FAILURE() << "'gpu' was accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("'gpu', expected auto, cpu or cuda"),
              std::string::npos)
        << error.what();
  }
}

TEST(ComputeDevice, AutoAndCpuResolveAsTheMachineAllows) {
  EXPECT_EQ(ResolveComputeDevice(ComputeDevice::kCpu), ComputeDevice::kCpu);
  const bool usable = CudaUnavailableReason().empty();
  EXPECT_EQ(usable, CudaBackendBuilt() && CudaDeviceCount() > 0);
  EXPECT_EQ(ResolveComputeDevice(ComputeDevice::kAuto),
            usable ? ComputeDevice::kCuda : ComputeDevice::kCpu);
  if (usable) {
    EXPECT_EQ(ResolveComputeDevice(ComputeDevice::kCuda), ComputeDevice::kCuda);
    EXPECT_FALSE(CudaDeviceDescription().empty());
    return;
  }
  // Without a usable GPU: --device cuda is refused with the reason, before any work.
  EXPECT_TRUE(CudaDeviceDescription().empty());
  try {
    ResolveComputeDevice(ComputeDevice::kCuda);
    ADD_FAILURE() << "CUDA was accepted without a usable device";
  } catch (const Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("--device cuda: "), std::string::npos) << message;
    EXPECT_NE(message.find(CudaUnavailableReason()), std::string::npos) << message;
  }
  EXPECT_THROW(MakeCudaRasterizer(), Error);
  GaussianMapperOptions options;
  options.device = ComputeDevice::kCuda;
  EXPECT_THROW(GaussianMapper(PinholeCamera(32, 24, 30.0, 30.0, 15.5, 11.5), options), Error);
}

TEST(ComputeDevice, AutoGivesAWorkingRasterizerAndMapper) {
  std::unique_ptr<Rasterizer> rasterizer = MakeRasterizer(ComputeDevice::kAuto);
  ASSERT_NE(rasterizer, nullptr);
  GaussianModel model(0);
  model.Append(1);  // a Gaussian 1 m in front of the camera
  model.position_z[0] = 1.0f;
  model.log_radius[0] = -3.0f;
  model.opacity_logit[0] = 2.0f;
  RenderView view;
  view.camera = PinholeCamera(32, 24, 30.0, 30.0, 15.5, 11.5);
  RenderOutput output;
  rasterizer->Forward(model, view, &output);
  EXPECT_GT(output.alpha.at(0, 11, 15), 0.5f);

  GaussianMapperOptions options;
  options.device = ComputeDevice::kAuto;
  const GaussianMapper mapper(view.camera, options);
  EXPECT_EQ(mapper.device(), ResolveComputeDevice(ComputeDevice::kAuto));
}

}  // namespace
}  // namespace rgbds

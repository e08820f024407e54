#pragma once

#include <memory>
#include <string>

#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// Where Gaussian rendering and training run. kAuto picks CUDA when this build has the CUDA
// back-end and a CUDA device is present, the CPU otherwise; kCuda insists (an error names why it
// cannot be used).
enum class ComputeDevice { kAuto, kCpu, kCuda };

// "auto", "cpu" or "cuda"; throws rgbds::Error naming the value otherwise.
ComputeDevice ParseComputeDevice(const std::string& name);
const char* ComputeDeviceName(ComputeDevice device);

// Whether this build has the CUDA back-end (nvcc was found at configure time).
bool CudaBackendBuilt();
// CUDA devices this process can use (0 without the back-end, a driver or a device).
int CudaDeviceCount();
// The first CUDA device in words ("NVIDIA H100 80GB HBM3 (compute 9.0, 79 GiB)"), or "" when none.
std::string CudaDeviceDescription();
// Why CUDA cannot be used here ("" when it can).
std::string CudaUnavailableReason();

// kAuto resolved as above; kCuda where CUDA cannot be used throws rgbds::Error with the reason.
ComputeDevice ResolveComputeDevice(ComputeDevice requested);

// The rasterizer of a (resolved or kAuto) device. The CUDA one uploads the model and downloads the
// images on every call (the Rasterizer interface works on host memory); training keeps the model
// on the device instead (GaussianMapper with GaussianMapperOptions::device = kCuda).
std::unique_ptr<Rasterizer> MakeRasterizer(ComputeDevice device,
                                           const RasterizerOptions& options = {});
// Throws rgbds::Error where CUDA cannot be used.
std::unique_ptr<Rasterizer> MakeCudaRasterizer(const RasterizerOptions& options = {});

}  // namespace rgbds

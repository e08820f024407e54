#include "rgbds/gaussian/compute_device.h"

#include "resident_trainer.h"
#include "rgbds/core/error.h"

#if RGBDS_HAVE_CUDA
#include "cuda/cuda_runtime.h"
#endif

namespace rgbds {

ComputeDevice ParseComputeDevice(const std::string& name) {
  if (name == "auto") return ComputeDevice::kAuto;
  if (name == "cpu") return ComputeDevice::kCpu;
  if (name == "cuda") return ComputeDevice::kCuda;
  ThrowError("compute device is '{}', expected auto, cpu or cuda", name);
}

const char* ComputeDeviceName(ComputeDevice device) {
  switch (device) {
    case ComputeDevice::kAuto:
      return "auto";
    case ComputeDevice::kCpu:
      return "cpu";
    case ComputeDevice::kCuda:
      return "cuda";
  }
  return "?";
}

#if RGBDS_HAVE_CUDA
bool CudaBackendBuilt() { return true; }
int CudaDeviceCount() { return cuda::DeviceCount(); }
std::string CudaDeviceDescription() {
  return cuda::DeviceCount() > 0 ? cuda::DeviceDescription(0) : std::string();
}
std::string CudaUnavailableReason() {
  const std::string reason = cuda::NoDeviceReason();
  return reason.empty() ? reason : "no usable CUDA device (" + reason + ")";
}
#else
bool CudaBackendBuilt() { return false; }
int CudaDeviceCount() { return 0; }
std::string CudaDeviceDescription() { return {}; }
std::string CudaUnavailableReason() {
  return "this build has no CUDA back-end (it was configured without nvcc, or with "
         "-DRGBDS_WITH_CUDA=OFF; reconfigure with the CUDA toolkit installed and "
         "-DRGBDS_WITH_CUDA=ON)";
}
std::unique_ptr<Rasterizer> MakeCudaRasterizer(const RasterizerOptions&) {
  ThrowError("--device cuda: {}", CudaUnavailableReason());
}
std::unique_ptr<ResidentTrainer> MakeCudaTrainer(const GaussianMapperOptions&) {
  ThrowError("--device cuda: {}", CudaUnavailableReason());
}
#endif

ComputeDevice ResolveComputeDevice(ComputeDevice requested) {
  if (requested == ComputeDevice::kCpu) return requested;
  const std::string reason = CudaUnavailableReason();
  if (requested == ComputeDevice::kCuda) {
    RGBDS_CHECK(reason.empty(), "--device cuda: {}; use --device cpu (or auto)", reason);
    return requested;
  }
  return reason.empty() ? ComputeDevice::kCuda : ComputeDevice::kCpu;
}

std::unique_ptr<Rasterizer> MakeRasterizer(ComputeDevice device, const RasterizerOptions& options) {
  return ResolveComputeDevice(device) == ComputeDevice::kCuda ? MakeCudaRasterizer(options)
                                                              : MakeCpuRasterizer(options);
}

}  // namespace rgbds

#include "cuda_runtime.h"

#include <cuda_runtime_api.h>

#include <fmt/format.h>

#include "rgbds/core/error.h"

namespace rgbds::cuda {

int DeviceCount() {
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess) {
    cudaGetLastError();  // clear the sticky error: the CPU back-end goes on
    return 0;
  }
  return count;
}

std::string NoDeviceReason() {
  int count = 0;
  const cudaError_t code = cudaGetDeviceCount(&count);
  if (code != cudaSuccess) {
    cudaGetLastError();
    return cudaGetErrorString(code);
  }
  return count > 0 ? "" : "no CUDA device";
}

std::string DeviceDescription(int device) {
  const int count = DeviceCount();
  RGBDS_CHECK(device >= 0 && device < count, "CUDA device {} does not exist ({} present)", device,
              count);
  cudaDeviceProp properties{};
  CheckCuda(cudaGetDeviceProperties(&properties, device), "cudaGetDeviceProperties");
  return fmt::format("{} (compute {}.{}, {:.0f} GiB)", properties.name, properties.major,
                     properties.minor,
                     static_cast<double>(properties.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0));
}

void CheckCuda(int code, const char* what) {
  if (code == cudaSuccess) return;
  const auto error = static_cast<cudaError_t>(code);
  ThrowError("CUDA: {} failed: {} ({})", what, cudaGetErrorString(error), cudaGetErrorName(error));
}

void CheckLaunch(const char* kernel) { CheckCuda(cudaGetLastError(), kernel); }

void* DeviceAllocate(std::size_t bytes) {
  if (bytes == 0) return nullptr;
  void* pointer = nullptr;
  const cudaError_t code = cudaMalloc(&pointer, bytes);
  if (code != cudaSuccess) {
    cudaGetLastError();
    ThrowError("CUDA: cannot allocate {:.1f} MiB of device memory: {}",
               static_cast<double>(bytes) / (1024.0 * 1024.0), cudaGetErrorString(code));
  }
  return pointer;
}

void DeviceFree(void* pointer) noexcept {
  if (pointer != nullptr) cudaFree(pointer);
}

void CopyToDevice(void* device, const void* host, std::size_t bytes) {
  if (bytes == 0) return;
  CheckCuda(cudaMemcpy(device, host, bytes, cudaMemcpyHostToDevice), "copy to the device");
}

void CopyToHost(void* host, const void* device, std::size_t bytes) {
  if (bytes == 0) return;
  CheckCuda(cudaMemcpy(host, device, bytes, cudaMemcpyDeviceToHost), "copy to the host");
}

void CopyOnDevice(void* destination, const void* source, std::size_t bytes) {
  if (bytes == 0) return;
  CheckCuda(cudaMemcpy(destination, source, bytes, cudaMemcpyDeviceToDevice), "device copy");
}

void FillZero(void* device, std::size_t bytes) {
  if (bytes == 0) return;
  CheckCuda(cudaMemset(device, 0, bytes), "cudaMemset");
}

void Synchronize(const char* what) { CheckCuda(cudaDeviceSynchronize(), what); }

}  // namespace rgbds::cuda

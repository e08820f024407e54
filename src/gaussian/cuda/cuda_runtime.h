#pragma once

// The CUDA runtime as the rest of the project sees it: device discovery, raw device memory and
// copies, and the error check every launch goes through. Plain C++ (no CUDA header), so host code
// of any module can use it; implemented in cuda_runtime.cc against cudart.

#include <cstddef>
#include <string>

namespace rgbds::cuda {

// CUDA devices usable by this process: 0 when there is none or the driver is missing (never
// throws, so a CUDA build still runs on the CPU on a machine without a GPU).
int DeviceCount();
// "NVIDIA H100 80GB HBM3 (compute 9.0, 79 GiB)"; throws rgbds::Error for a bad index.
std::string DeviceDescription(int device = 0);
// Why DeviceCount() is 0, in words ("no CUDA driver", "no device"), or "" when it is not.
std::string NoDeviceReason();

// Throws rgbds::Error naming `what` when `code` (a cudaError_t) is not cudaSuccess. Kernels are
// checked after launch with CheckLaunch(), which reads cudaGetLastError().
void CheckCuda(int code, const char* what);
void CheckLaunch(const char* kernel);

// Raw device memory (cudaMalloc / cudaFree) and synchronous copies on the default stream.
void* DeviceAllocate(std::size_t bytes);
void DeviceFree(void* pointer) noexcept;
void CopyToDevice(void* device, const void* host, std::size_t bytes);
void CopyToHost(void* host, const void* device, std::size_t bytes);
void CopyOnDevice(void* destination, const void* source, std::size_t bytes);
void FillZero(void* device, std::size_t bytes);
// Waits for all work on the device (and reports an asynchronous kernel error).
void Synchronize(const char* what);

}  // namespace rgbds::cuda

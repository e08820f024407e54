#pragma once

// DeviceArray<T>: a typed, growable device allocation (like a std::vector that lives on the GPU).
// Resize() keeps the allocation when it is large enough, so buffers reused across iterations do not
// reallocate; it does not preserve the contents unless asked (Resize(n, /*keep=*/true)).

#include <cstddef>
#include <utility>
#include <vector>

#include "cuda_runtime.h"

namespace rgbds::cuda {

template <typename T>
class DeviceArray {
 public:
  DeviceArray() = default;
  explicit DeviceArray(std::size_t size) { Resize(size); }
  ~DeviceArray() { DeviceFree(data_); }
  DeviceArray(const DeviceArray&) = delete;
  DeviceArray& operator=(const DeviceArray&) = delete;
  DeviceArray(DeviceArray&& other) noexcept { *this = std::move(other); }
  DeviceArray& operator=(DeviceArray&& other) noexcept {
    std::swap(data_, other.data_);
    std::swap(size_, other.size_);
    std::swap(capacity_, other.capacity_);
    return *this;
  }

  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  bool empty() const { return size_ == 0; }
  std::size_t bytes() const { return size_ * sizeof(T); }

  // Grows the allocation by half again beyond `size` when it must grow (amortised reuse).
  void Resize(std::size_t size, bool keep = false) {
    if (size > capacity_) {
      const std::size_t capacity = size + size / 2;
      T* grown = static_cast<T*>(DeviceAllocate(capacity * sizeof(T)));
      if (keep && size_ > 0) CopyOnDevice(grown, data_, size_ * sizeof(T));
      DeviceFree(data_);
      data_ = grown;
      capacity_ = capacity;
    }
    size_ = size;
  }
  void Zero() { FillZero(data_, bytes()); }

  void Upload(const T* host, std::size_t size) {
    Resize(size);
    CopyToDevice(data_, host, size * sizeof(T));
  }
  void Upload(const std::vector<T>& host) { Upload(host.data(), host.size()); }
  void Download(T* host) const { CopyToHost(host, data_, bytes()); }
  std::vector<T> Download() const {
    std::vector<T> host(size_);
    Download(host.data());
    return host;
  }
  void Download(std::vector<T>* host) const {
    host->resize(size_);
    Download(host->data());
  }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

}  // namespace rgbds::cuda

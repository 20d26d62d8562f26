// Owning device arrays (cudaMalloc) and page-locked host arrays (cudaMallocHost, which
// copies to and from the device run at full speed and asynchronously), moved, never
// copied.
#pragma once

#include <cstddef>
#include <utility>

#include "cuda_check.hpp"

namespace mps::cuda {

template <class T>
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  explicit DeviceBuffer(std::size_t n) { resize(n); }
  ~DeviceBuffer() { cudaFree(ptr_); }
  DeviceBuffer(DeviceBuffer&& o) noexcept : ptr_(std::exchange(o.ptr_, nullptr)), n_(o.n_) {}
  DeviceBuffer& operator=(DeviceBuffer&& o) noexcept {
    std::swap(ptr_, o.ptr_);
    std::swap(n_, o.n_);
    return *this;
  }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  void resize(std::size_t n) {
    if (n == n_) return;
    cudaFree(ptr_);
    ptr_ = nullptr;
    n_ = n;
    if (n > 0) MPS_CUDA_CHECK(cudaMalloc(&ptr_, n * sizeof(T)));
  }
  T* get() { return ptr_; }
  const T* get() const { return ptr_; }
  std::size_t size() const { return n_; }
  void upload(const T* h_src, std::size_t n, cudaStream_t s) {
    MPS_CUDA_CHECK(cudaMemcpyAsync(ptr_, h_src, n * sizeof(T), cudaMemcpyHostToDevice, s));
  }
  void download(T* h_dst, std::size_t n, cudaStream_t s) const {
    MPS_CUDA_CHECK(cudaMemcpyAsync(h_dst, ptr_, n * sizeof(T), cudaMemcpyDeviceToHost, s));
  }
  void copy_from(const DeviceBuffer& src, std::size_t n, cudaStream_t s) {
    MPS_CUDA_CHECK(cudaMemcpyAsync(ptr_, src.get(), n * sizeof(T), cudaMemcpyDeviceToDevice, s));
  }

 private:
  T* ptr_ = nullptr;
  std::size_t n_ = 0;
};

// Page-locked host memory; grows only (a halo's size changes with every rebuild).
template <class T>
class PinnedBuffer {
 public:
  PinnedBuffer() = default;
  ~PinnedBuffer() { cudaFreeHost(ptr_); }
  PinnedBuffer(PinnedBuffer&& o) noexcept
      : ptr_(std::exchange(o.ptr_, nullptr)), capacity_(std::exchange(o.capacity_, 0)) {}
  PinnedBuffer& operator=(PinnedBuffer&& o) noexcept {
    std::swap(ptr_, o.ptr_);
    std::swap(capacity_, o.capacity_);
    return *this;
  }
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;

  void reserve(std::size_t n) {
    if (n <= capacity_) return;
    MPS_CUDA_CHECK(cudaFreeHost(ptr_));
    ptr_ = nullptr;
    capacity_ = 0;
    MPS_CUDA_CHECK(cudaMallocHost(&ptr_, n * sizeof(T)));
    capacity_ = n;
  }
  T* get() { return ptr_; }

 private:
  T* ptr_ = nullptr;
  std::size_t capacity_ = 0;
};

}  // namespace mps::cuda

// Owning device array (cudaMalloc), moved, never copied.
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

}  // namespace mps::cuda

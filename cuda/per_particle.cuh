// One thread per particle, for the updates between neighbour stages.
#pragma once

#include "cuda_check.hpp"

namespace mps::cuda {

template <class Fn>
__global__ void per_particle_kernel(int n, Fn fn) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i < n) fn(i);
}

template <class Fn>
void launch_per_particle(int n, cudaStream_t stream, const char* what, Fn fn) {
  if (n == 0) return;
  constexpr int kBlock = 256;
  per_particle_kernel<<<(n + kBlock - 1) / kBlock, kBlock, 0, stream>>>(n, fn);
  MPS_CUDA_LAUNCHED(what);
}

}  // namespace mps::cuda

// Proc 6 input: the largest fluid speed, by a block reduction and one atomic per block.
#include <cub/block/block_reduce.cuh>

#include "mps/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 256;

__global__ void max_speed2_kernel(ParticleView p, unsigned int* d_max_bits) {
  using Reduce = cub::BlockReduce<real, kBlock>;
  __shared__ typename Reduce::TempStorage temp;
  real v = 0;
  for (int i = int(blockIdx.x * blockDim.x + threadIdx.x); i < p.n;
       i += int(gridDim.x * blockDim.x))
    v = fmax(v, fluid_speed2(p, i));
  const real block_max = Reduce(temp).Reduce(v, [](real a, real b) { return fmax(a, b); });
  if (threadIdx.x == 0) atomicMax(d_max_bits, __float_as_uint(float(block_max)));
}

}  // namespace

void launch_max_speed2(const StageArgs& a, unsigned int* d_max_bits) {
  MPS_CUDA_CHECK(cudaMemsetAsync(d_max_bits, 0, sizeof(unsigned int), a.stream));
  const int blocks = max(1, min(1024, (a.p.n + kBlock - 1) / kBlock));
  max_speed2_kernel<<<blocks, kBlock, 0, a.stream>>>(a.p, d_max_bits);
  MPS_CUDA_LAUNCHED("max speed");
}

}  // namespace mps::cuda

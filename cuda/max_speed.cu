// Proc 6 input: the largest fluid speed, by block reductions and one atomic per block;
// beside it the number of inactive particles and, for the list engine, the largest
// fluid displacement since the last sort.
#include <cub/block/block_reduce.cuh>

#include "mps/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 256;

__device__ real displacement2(const ParticleView& p, const Vec4* ref, int i) {
  if (ref == nullptr || !is_fluid(p.type[i])) return real(0);
  const Vec3 r = p.pos[i];
  const Vec4 q = ref[i];
  return norm2(Vec3{r.x - q.x, r.y - q.y, r.z - q.z});
}

__global__ void max_speed2_kernel(ParticleView p, const Vec4* ref, unsigned int* d_out) {
  using Reduce = cub::BlockReduce<real, kBlock>;
  using Count = cub::BlockReduce<unsigned int, kBlock>;
  __shared__ typename Reduce::TempStorage temp;
  __shared__ typename Count::TempStorage count_temp;
  const auto max = [](real a, real b) { return fmax(a, b); };
  real v = 0, d = 0;
  unsigned int inactive = 0;
  for (int i = int(blockIdx.x * blockDim.x + threadIdx.x); i < p.n;
       i += int(gridDim.x * blockDim.x)) {
    v = fmax(v, fluid_speed2(p, i));
    d = fmax(d, displacement2(p, ref, i));
    inactive += !is_active(p.type[i]);
  }
  const real block_v = Reduce(temp).Reduce(v, max);
  const unsigned int block_inactive = Count(count_temp).Sum(inactive);
  __syncthreads();  // the temporary storage is reused
  const real block_d = Reduce(temp).Reduce(d, max);
  if (threadIdx.x == 0) {
    atomicMax(d_out, __float_as_uint(float(block_v)));
    atomicMax(d_out + 1, __float_as_uint(float(block_d)));
    atomicAdd(d_out + 2, block_inactive);
  }
}

}  // namespace

void launch_max_speed2(const StageArgs& a, const Vec4* d_ref, unsigned int* d_out) {
  MPS_CUDA_CHECK(cudaMemsetAsync(d_out, 0, 3 * sizeof(unsigned int), a.stream));
  const int blocks = max(1, min(1024, (a.p.n + kBlock - 1) / kBlock));
  max_speed2_kernel<<<blocks, kBlock, 0, a.stream>>>(a.p, d_ref, d_out);
  MPS_CUDA_LAUNCHED("max speed");
}

}  // namespace mps::cuda

// The step's reductions on the GPU: the largest fluid speed (Proc 6 needs it for dt),
// the largest particle displacement since the last sort (the list engine's check) and the
// number of inactive particles. The correction kernel reduces them as it goes: one
// atomic per block into device accumulators, and the last block to finish publishes
// the totals to mapped host memory and clears the accumulators for the next step, so
// the host needs neither a copy nor a memset, only the stream synchronisation; it leaves
// a device copy of the totals too. In the step loop that runs on the GPU (step_loop.hpp)
// that block finishes the step instead of publishing to the host: a kernel fewer a step.
// With particle shifting the shift kernel reduces instead, after the step's last move.
#pragma once

#include <cub/block/block_reduce.cuh>

#include "cuda_check.hpp"
#include "physics/particle_update.hpp"
#include "step_loop.hpp"

namespace mps::cuda {

struct StepReductions {
  // speed^2 bits, displacement^2 bits, inactive, blocks; then the last step's first three
  static constexpr int kWords = 7;
  static constexpr int kLast = 4;  // where the last step's totals start
  unsigned int* d_acc = nullptr;
  volatile unsigned int* h_out = nullptr;  // mapped pinned host memory: the first three
  LoopEnd end;                // on: the step loop's, finished here instead of publishing to h_out
  bool solids_fixed = false;  // no solid moves: only the fluid's displacements count
  MPS_HD bool on() const { return d_acc != nullptr; }
};

// Walls and dummies count too where solids move (rigid_motion.hpp); fixed, they stay put.
__device__ __forceinline__ real displacement2(const ParticleView& p, const Vec4* ref, int i,
                                              bool solids_fixed) {
  const std::int8_t type = p.type[i];
  if (ref == nullptr || !is_active(type) || (solids_fixed && !is_fluid(type))) return real(0);
  const Vec3 r = p.pos[i];
  const Vec4 q = ref[i];
  return norm2(Vec3{r.x - q.x, r.y - q.y, r.z - q.z});
}

// Non-negative floats order as their bit patterns, so atomicMax on the bits is a max.
// kEndsLoopStep: the last block finishes the step loop's step (r.end) instead of
// publishing to the host; a kernel without it has no graph call (Nsight Compute profiles
// only those).
template <int kBlock, bool kEndsLoopStep>
__device__ void reduce_step(const StepReductions& r, real speed2, real disp2,
                            unsigned int inactive) {
  using Max = cub::BlockReduce<real, kBlock>;
  using Sum = cub::BlockReduce<unsigned int, kBlock>;
  __shared__ typename Max::TempStorage max_temp;
  __shared__ typename Sum::TempStorage sum_temp;
  const auto max = [](real a, real b) { return fmax(a, b); };
  const real block_speed2 = Max(max_temp).Reduce(speed2, max);
  const unsigned int block_inactive = Sum(sum_temp).Sum(inactive);
  __syncthreads();  // max_temp is reused
  const real block_disp2 = Max(max_temp).Reduce(disp2, max);
  if (threadIdx.x != 0) return;
  atomicMax(r.d_acc, __float_as_uint(float(block_speed2)));
  atomicMax(r.d_acc + 1, __float_as_uint(float(block_disp2)));
  atomicAdd(r.d_acc + 2, block_inactive);
  __threadfence();  // this block's results land before its ticket
  if (atomicAdd(r.d_acc + 3, 1u) != gridDim.x - 1) return;
  unsigned int totals[3];
  for (int k = 0; k < 3; ++k) {
    totals[k] = atomicExch(r.d_acc + k, 0u);
    r.d_acc[StepReductions::kLast + k] = totals[k];
  }
  atomicExch(r.d_acc + 3, 0u);
  if constexpr (kEndsLoopStep) {
    finish_step(r.end, totals);
  } else {
    for (int k = 0; k < 3; ++k) r.h_out[k] = totals[k];
    __threadfence_system();
  }
}

constexpr int kReduceBlock = 256;

// A per-particle update (a particle's last move of the step) and, where r is on, the
// step's reductions on the updated state.
template <bool kEndsLoopStep, class Update>
__global__ void update_and_reduce_kernel(ParticleView p, Update update, const Vec4* ref,
                                         StepReductions r) {
  real speed2 = 0, disp2 = 0;
  unsigned int inactive = 0;
  for (int i = int(blockIdx.x * blockDim.x + threadIdx.x); i < p.n;
       i += int(gridDim.x * blockDim.x)) {
    update(i);
    speed2 = fmax(speed2, fluid_speed2(p, i));
    disp2 = fmax(disp2, displacement2(p, ref, i, r.solids_fixed));
    inactive += !is_active(p.type[i]);
  }
  if (r.on()) reduce_step<kReduceBlock, kEndsLoopStep>(r, speed2, disp2, inactive);  // uniform
}

inline int multiprocessor_count() {
  int device = 0, sms = 0;
  MPS_CUDA_CHECK(cudaGetDevice(&device));
  MPS_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
  return sms;
}

template <class Update>
void launch_update_and_reduce(const ParticleView& p, Update update, const Vec4* ref,
                              const StepReductions& r, cudaStream_t stream, const char* what) {
  // Enough blocks to fill the GPU, few enough that the per-block atomics stay cheap.
  static const int sms = multiprocessor_count();
  const int blocks = max(1, min(8 * sms, (p.n + kReduceBlock - 1) / kReduceBlock));
  if (r.on() && r.end.on())
    update_and_reduce_kernel<true><<<blocks, kReduceBlock, 0, stream>>>(p, update, ref, r);
  else
    update_and_reduce_kernel<false><<<blocks, kReduceBlock, 0, stream>>>(p, update, ref, r);
  MPS_CUDA_LAUNCHED(what);
}

}  // namespace mps::cuda

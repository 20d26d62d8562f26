// Proc 4 + 5: pressure gradient, then the corrected velocity and position.
#include "physics/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {

void launch_pressure_gradient(const StageArgs& a) {
  with_gradient_term(a.scheme, a.gradient_form, a.p, a.k, [&](auto term) {
    launch_engine(term, a.g, a.cfg, a.stream, "pressure gradient");
  });
}

namespace {

constexpr int kBlock = 256;

int multiprocessor_count() {
  int device = 0, sms = 0;
  MPS_CUDA_CHECK(cudaGetDevice(&device));
  MPS_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
  return sms;
}

// Proc 5 and, on the corrected state, the step's reductions (step_reductions.cuh).
__global__ void correct_kernel(ParticleView p, const double* d_dt, GridGeometry grid,
                               const Vec4* d_ref, StepReductions reductions) {
  real speed2 = 0, disp2 = 0;
  unsigned int inactive = 0;
  const real dt = real(*d_dt);
  for (int i = int(blockIdx.x * blockDim.x + threadIdx.x); i < p.n;
       i += int(gridDim.x * blockDim.x)) {
    correct(p, i, dt, grid);
    speed2 = fmax(speed2, fluid_speed2(p, i));
    disp2 = fmax(disp2, displacement2(p, d_ref, i));
    inactive += !is_active(p.type[i]);
  }
  reduce_step<kBlock>(reductions, speed2, disp2, inactive);
}

}  // namespace

void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid,
                    const Vec4* d_ref, const StepReductions& reductions) {
  // Enough blocks to fill the GPU, few enough that the per-block atomics stay cheap.
  static const int sms = multiprocessor_count();
  const int blocks = max(1, min(8 * sms, (a.p.n + kBlock - 1) / kBlock));
  correct_kernel<<<blocks, kBlock, 0, a.stream>>>(a.p, d_dt, grid, d_ref, reductions);
  MPS_CUDA_LAUNCHED("correct");
}

}  // namespace mps::cuda

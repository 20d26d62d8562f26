// Launchers of the GPU stages, one file per stage. All take plain device pointers.
#pragma once

#include <cuda_runtime.h>

#include "mps/bucket_grid.hpp"
#include "mps/pair_terms.hpp"
#include "mps/params.hpp"
#include "neighbour_engines.cuh"

namespace mps::cuda {

struct StageArgs {
  ParticleView p;  // device pointers
  StageConstants k;
  DeviceBuckets g;
  EngineConfig cfg;
  Scheme scheme = Scheme::kPFlow;
  cudaStream_t stream = nullptr;
};

// Neighbour passes: raw results in accel / number_density + pressure / min_pressure.
void launch_viscosity(const StageArgs& a);
void launch_collision(const StageArgs& a);
void launch_number_density(const StageArgs& a);
void launch_min_pressure(const StageArgs& a);
void launch_pressure_gradient(const StageArgs& a);

// Per-particle updates; d_dt is the step's dt in device memory.
void launch_predict(const StageArgs& a, const double* d_dt);
void launch_apply_collision(const StageArgs& a, const double* d_dt);
void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid);
// Largest squared fluid speed and squared displacement from d_ref (0 without it) as
// float bits (non-negative floats order as integers) in d_out[0] and [1]; the number
// of inactive particles in d_out[2].
void launch_max_speed2(const StageArgs& a, const Vec4* d_ref, unsigned int* d_out);

}  // namespace mps::cuda

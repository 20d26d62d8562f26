// Benchmark helpers of the CUDA backend, free of CUDA types. Without CUDA they report
// that no GPU is available.
#pragma once

#include <string>

#include "mps/solver.hpp"

namespace mps::bench {

struct Ceilings {
  double copy_gb_s = 0;     // device-to-device copy, bytes read + written per second / 1e9
  double fp32_tflop_s = 0;  // FP32 fused multiply-add rate, 2 flops each
};

// Measured on the current device (median of repeated runs, CUDA events).
Ceilings measure_gpu_ceilings();

// Free device memory now [bytes].
double gpu_free_bytes();

// Milliseconds of one neighbour pass on the solver's current state with another
// engine (CUDA events around the launch); the solver's own engine is kept.
double time_gpu_pass(Solver& solver, Stage stage, const std::string& engine, int block_size);

// Sorts by bucket (each with a list build for the list engine) the solver has made.
long gpu_sort_count(Solver& solver);

}  // namespace mps::bench

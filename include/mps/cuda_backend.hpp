// Entry points of the CUDA backend, free of CUDA types (cuNSearch style).
#pragma once

#include <memory>
#include <string>

#include "mps/solver.hpp"

namespace mps {

// Number of usable CUDA devices (0 when the build has no CUDA or no GPU is present).
int cuda_device_count();
// "NVIDIA H100 80GB HBM3, 132 SMs, 79.1 GiB" for the current device, "" when none.
std::string cuda_device_description();
// Throws std::runtime_error when no GPU or not enough GPU memory is found.
std::unique_ptr<Solver> make_cuda_solver(const Case& c, const SolverOptions& options);

}  // namespace mps

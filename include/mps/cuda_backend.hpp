// What the rest of the program asks of the CUDA build, free of CUDA types (cuNSearch
// style). Solvers on the GPU come from make_solver(Backend::kCuda, ...).
#pragma once

#include <string>

namespace mps {

// Number of usable CUDA devices (0 when the build has no CUDA or no GPU is present).
int cuda_device_count();
// "NVIDIA H100 80GB HBM3, 132 SMs, 79.1 GiB" for the current device, "" when none.
std::string cuda_device_description();
// The current device's 16-byte UUID as 32 hex digits (ranks that print the same share a
// GPU, whatever CUDA_VISIBLE_DEVICES numbers it), "" when none.
std::string cuda_device_uuid();
// Takes this rank's GPU (select_device_for_rank) and makes its context: the driver's
// start-up, a quarter of a second on an H100, which a run overlaps with reading its case.
// Throws where there is no GPU.
void start_cuda_device();

}  // namespace mps

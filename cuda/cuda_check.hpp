// Every CUDA call and launch is checked; a failure throws with what was being done.
#pragma once

#include <cuda_runtime.h>

#include <stdexcept>
#include <string>

namespace mps::cuda {

inline void check(cudaError_t err, const char* what, const char* file, int line) {
  if (err != cudaSuccess)
    throw std::runtime_error(std::string("CUDA error while ") + what + " (" + file + ":" +
                             std::to_string(line) + "): " + cudaGetErrorName(err) + ": " +
                             cudaGetErrorString(err));
}

}  // namespace mps::cuda

#define MPS_CUDA_CHECK(call) ::mps::cuda::check((call), #call, __FILE__, __LINE__)
// After a kernel launch: launch-configuration errors now, execution errors at the next sync.
#define MPS_CUDA_LAUNCHED(what) ::mps::cuda::check(cudaGetLastError(), what, __FILE__, __LINE__)

#include <stdexcept>

#include "mps/cuda_backend.hpp"
#include "mps/gpu_bench.hpp"
#include "mps/solver.hpp"

namespace mps {

#ifndef MPS_HAVE_CUDA
int cuda_device_count() {
  return 0;
}
std::string cuda_device_description() {
  return "";
}
std::unique_ptr<Solver> make_cuda_solver(const Case&, const SolverOptions&) {
  throw std::runtime_error("this build of mpsflow has no CUDA backend (nvcc was not found)");
}
namespace bench {
Ceilings measure_gpu_ceilings() {
  throw std::runtime_error("no CUDA backend in this build");
}
double gpu_free_bytes() {
  return 0;
}
double time_gpu_pass(Solver&, Stage, const std::string&, int) {
  throw std::runtime_error("no CUDA backend in this build");
}
long gpu_sort_count(Solver&) {
  throw std::runtime_error("no CUDA backend in this build");
}
}  // namespace bench
#endif

std::unique_ptr<Solver> make_solver(Backend backend, const Case& c, const SolverOptions& options) {
  if (backend == Backend::kCuda) return make_cuda_solver(c, options);
  if (!options.engine.empty() && options.engine != "opt1" && options.engine != "simd")
    throw std::runtime_error("unknown CPU engine '" + options.engine + "' (opt1, simd)");
  return std::make_unique<Solver>(c, options);
}

}  // namespace mps

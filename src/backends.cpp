// Backend choice: make_solver() over the CPU and (when built) CUDA backends.
#include <stdexcept>
#include <string>

#include "bench/gpu_bench.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "solver/step_backend.hpp"

namespace mps {

#ifndef MPS_HAVE_CUDA
int cuda_device_count() {
  return 0;
}
std::string cuda_device_description() {
  return "";
}
std::string cuda_device_uuid() {
  return "";
}
void start_cuda_device() {
  throw std::runtime_error("this build of mpsflow has no CUDA backend (nvcc was not found)");
}
std::unique_ptr<StepBackend> make_cuda_backend(const StepContext&, ParticleSet,
                                               const SolverOptions&) {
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
int gpu_list_capacity(Solver&) {
  throw std::runtime_error("no CUDA backend in this build");
}
void set_gpu_list_capacity(Solver&, int) {
  throw std::runtime_error("no CUDA backend in this build");
}
bool gpu_fluid_indexed(Solver&) {
  throw std::runtime_error("no CUDA backend in this build");
}
RebuildTimes time_gpu_rebuild(Solver&, int) {
  throw std::runtime_error("no CUDA backend in this build");
}
GpuLists gpu_neighbour_lists(Solver&, ListBuilder, bool) {
  throw std::runtime_error("no CUDA backend in this build");
}
}  // namespace bench
#endif

// Case options the CUDA backend does not implement yet: refused, never ignored.
std::unique_ptr<Solver> make_solver(Backend backend, const PhysicsParams& params,
                                    ParticleSet particles, const SolverOptions& options,
                                    const SolverStart& start) {
  const BackendFactory factory = backend == Backend::kCuda ? make_cuda_backend : make_cpu_backend;
  return std::make_unique<Solver>(factory, params, std::move(particles), options, start);
}

std::unique_ptr<Solver> make_solver(Backend backend, const Case& c, const SolverOptions& options) {
  return make_solver(backend, c.physics, c.particles, options, {});
}

}  // namespace mps

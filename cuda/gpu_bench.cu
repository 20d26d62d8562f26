#include <algorithm>
#include <stdexcept>
#include <vector>

#include "bench/gpu_bench.hpp"
#include "cuda_backend.hpp"
#include "device_buffer.hpp"

namespace mps::bench {
namespace {

constexpr int kFmaPerThread = 4096;

// Eight independent chains per thread keep the FMA pipes full.
__global__ void fma_kernel(float* out, float seed) {
  float a[8];
#pragma unroll
  for (int k = 0; k < 8; ++k) a[k] = seed + float(threadIdx.x + k);
  for (int it = 0; it < kFmaPerThread / 8; ++it)
#pragma unroll
    for (int k = 0; k < 8; ++k) a[k] = fmaf(a[k], 0.999999f, 1e-7f);
  float s = 0;
#pragma unroll
  for (int k = 0; k < 8; ++k) s += a[k];
  if (s == 12345.0f) out[0] = s;  // keeps the loop alive, never true in practice
}

template <class Fn>
double median_ms(int reps, Fn&& fn) {
  cudaEvent_t a, b;
  MPS_CUDA_CHECK(cudaEventCreate(&a));
  MPS_CUDA_CHECK(cudaEventCreate(&b));
  std::vector<float> t;
  for (int r = 0; r < reps + 2; ++r) {  // two warm-up runs
    MPS_CUDA_CHECK(cudaEventRecord(a));
    fn();
    MPS_CUDA_CHECK(cudaEventRecord(b));
    MPS_CUDA_CHECK(cudaEventSynchronize(b));
    float ms = 0;
    MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, a, b));
    if (r >= 2) t.push_back(ms);
  }
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

Ceilings measure_gpu_ceilings() {
  Ceilings c;
  const std::size_t bytes = std::size_t(1) << 30;
  cuda::DeviceBuffer<unsigned char> src(bytes), dst(bytes);
  MPS_CUDA_CHECK(cudaMemset(src.get(), 1, bytes));
  const double copy_ms = median_ms(10, [&] {
    MPS_CUDA_CHECK(cudaMemcpyAsync(dst.get(), src.get(), bytes, cudaMemcpyDeviceToDevice));
  });
  c.copy_gb_s = 2.0 * double(bytes) / (copy_ms * 1e-3) / 1e9;

  int dev = 0, sms = 0;
  MPS_CUDA_CHECK(cudaGetDevice(&dev));
  MPS_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev));
  const int blocks = sms * 16, threads = 256;
  cuda::DeviceBuffer<float> out(1);
  const double fma_ms = median_ms(10, [&] {
    fma_kernel<<<blocks, threads>>>(out.get(), 1.0f);
    MPS_CUDA_LAUNCHED("fma ceiling");
  });
  c.fp32_tflop_s = 2.0 * double(blocks) * threads * kFmaPerThread / (fma_ms * 1e-3) / 1e12;
  return c;
}

double gpu_free_bytes() {
  std::size_t free_bytes = 0, total = 0;
  MPS_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total));
  return double(free_bytes);
}

namespace {

cuda::CudaBackend& cuda_backend_of(Solver& solver) {
  auto* gpu = dynamic_cast<cuda::CudaBackend*>(&solver.backend());
  if (!gpu) throw std::invalid_argument("needs a solver on the CUDA backend");
  return *gpu;
}

}  // namespace

double time_gpu_pass(Solver& solver, Stage stage, const std::string& engine, int block_size) {
  cuda::CudaBackend* gpu = &cuda_backend_of(solver);
  SolverOptions o;
  o.engine = engine;
  o.block_size = block_size;
  const cuda::EngineConfig keep = gpu->engine();
  gpu->set_engine(cuda::engine_config(o));
  gpu->ensure_list();  // a list engine's build is not part of its pass
  cudaEvent_t a, b;
  MPS_CUDA_CHECK(cudaEventCreate(&a));
  MPS_CUDA_CHECK(cudaEventCreate(&b));
  MPS_CUDA_CHECK(cudaEventRecord(a, gpu->stream()));
  gpu->neighbour_pass(stage);
  MPS_CUDA_CHECK(cudaEventRecord(b, gpu->stream()));
  MPS_CUDA_CHECK(cudaEventSynchronize(b));
  float ms = 0;
  MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, a, b));
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  gpu->set_engine(keep);
  return ms;
}

long gpu_sort_count(Solver& solver) {
  return cuda_backend_of(solver).sort_count();
}

}  // namespace mps::bench

// What a step's launch structure costs on the GPU, apart from its work: microseconds per
// iteration of k small kernels (one read-modify-write of 225k floats each, about a step's
// per-particle kernel) launched as a host graph and synchronised (the host-stepped run),
// and as the body of a graph's WHILE node, plain or behind SWITCH nodes. This decided
// where cuda/step_loop.hpp puts the rebuild: outside the loop's body.
//   usage: graph-loop-cost [iterations]
#include <cuda_runtime.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

#include "graph_nodes.hpp"

namespace {

void check(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return;
  std::fprintf(stderr, "%s: %s\n", what, cudaGetErrorString(e));
  std::exit(1);
}
#define CHECK(call) check((call), #call)

constexpr int kN = 225000;

__global__ void touch(float* a, int n) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i < n) a[i] = a[i] * 0.999f + 1.f;
}
// The same, launched as a programmatic dependent of the kernel before it: its blocks may
// start as the one before drains, and wait for its results here.
__global__ void touch_after(float* a, int n) {
  cudaTriggerProgrammaticLaunchCompletion();
  cudaGridDependencySynchronize();
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i < n) a[i] = a[i] * 0.999f + 1.f;
}
__global__ void count_down(int* left, cudaGraphConditionalHandle loop) {
  if (--*left <= 0) cudaGraphSetConditional(loop, 0);
}

struct Bench {
  cudaStream_t stream = nullptr;
  float* data = nullptr;
  int* left = nullptr;

  bool dependent = false;  // kernels after the first launched as programmatic dependents

  void kernels(int k) const {
    for (int j = 0; j < k; ++j) {
      if (!dependent || j == 0) {
        touch<<<(kN + 255) / 256, 256, 0, stream>>>(data, kN);
        continue;
      }
      cudaLaunchConfig_t config{};
      config.gridDim = dim3((kN + 255) / 256);
      config.blockDim = dim3(256);
      config.stream = stream;
      cudaLaunchAttribute attribute{};
      attribute.id = cudaLaunchAttributeProgrammaticStreamSerialization;
      attribute.val.programmaticStreamSerializationAllowed = 1;
      config.attrs = &attribute;
      config.numAttrs = 1;
      CHECK(cudaLaunchKernelEx(&config, touch_after, data, kN));
    }
  }
  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  // Host: one graph of k kernels, launched and synchronised per iteration.
  double host(int k, int iterations) const {
    cudaGraph_t g = nullptr;
    CHECK(cudaStreamBeginCapture(stream, cudaStreamCaptureModeThreadLocal));
    kernels(k);
    CHECK(cudaStreamEndCapture(stream, &g));
    cudaGraphExec_t exec = nullptr;
    CHECK(cudaGraphInstantiate(&exec, g, 0));
    double t0 = 0;
    for (int i = -100; i < iterations; ++i) {
      if (i == 0) t0 = now();
      CHECK(cudaGraphLaunch(exec, stream));
      CHECK(cudaStreamSynchronize(stream));
    }
    const double us = (now() - t0) / iterations * 1e6;
    CHECK(cudaGraphExecDestroy(exec));
    CHECK(cudaGraphDestroy(g));
    return us;
  }
  // Device: WHILE { k kernels, then `switches` SWITCH nodes of k_inner kernels, counter }.
  double loop(int k, int switches, int k_inner, int iterations) const {
    cudaGraph_t g = nullptr;
    CHECK(cudaGraphCreate(&g, 0));
    cudaGraphConditionalHandle on{};
    CHECK(cudaGraphConditionalHandleCreate(&on, g, 1, cudaGraphCondAssignDefault));
    cudaGraph_t body = nullptr;
    mps::cuda::add_conditional(g, {}, on, cudaGraphCondTypeWhile, 1, &body);
    auto last = mps::cuda::capture_into(body, {}, stream, [&] { kernels(k); });
    for (int s = 0; s < switches; ++s) {
      cudaGraphConditionalHandle which{};
      CHECK(cudaGraphConditionalHandleCreate(&which, g, 0, cudaGraphCondAssignDefault));
      cudaGraph_t sides[2] = {};
      last = {mps::cuda::add_conditional(body, last, which, cudaGraphCondTypeSwitch, 2, sides)};
      for (cudaGraph_t side : sides)
        mps::cuda::capture_into(side, {}, stream, [&] { kernels(k_inner); });
    }
    mps::cuda::capture_into(body, last, stream, [&] { count_down<<<1, 1, 0, stream>>>(left, on); });
    cudaGraphExec_t exec = nullptr;
    CHECK(cudaGraphInstantiate(&exec, g, 0));
    double us = 0;
    for (int rep = 0; rep < 2; ++rep) {  // the first warms up
      CHECK(cudaMemcpyAsync(left, &iterations, sizeof(int), cudaMemcpyHostToDevice, stream));
      CHECK(cudaStreamSynchronize(stream));
      const double t0 = now();
      CHECK(cudaGraphLaunch(exec, stream));
      CHECK(cudaStreamSynchronize(stream));
      us = (now() - t0) / iterations * 1e6;
    }
    CHECK(cudaGraphExecDestroy(exec));
    CHECK(cudaGraphDestroy(g));
    return us;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const int iterations = argc > 1 ? std::atoi(argv[1]) : 5000;
  Bench b;
  CHECK(cudaStreamCreateWithFlags(&b.stream, cudaStreamNonBlocking));
  CHECK(cudaMalloc(&b.data, kN * sizeof(float)));
  CHECK(cudaMalloc(&b.left, sizeof(int)));
  CHECK(cudaMemset(b.data, 0, kN * sizeof(float)));
  cudaDeviceProp prop{};
  CHECK(cudaGetDeviceProperties(&prop, 0));
  std::printf("%s; us per iteration of %d (kernels of %d floats)\n", prop.name, iterations, kN);
  std::printf("  host graph + sync,        1 kernel            %7.2f\n", b.host(1, iterations));
  std::printf("  host graph + sync,        9 kernels           %7.2f\n", b.host(9, iterations));
  std::printf("  WHILE body,               1 kernel            %7.2f\n",
              b.loop(1, 0, 0, iterations));
  std::printf("  WHILE body,               9 kernels           %7.2f\n",
              b.loop(9, 0, 0, iterations));
  std::printf("  WHILE body,              12 kernels           %7.2f\n",
              b.loop(12, 0, 0, iterations));
  b.dependent = true;
  std::printf("  host graph + sync,        9 kernels, PDL      %7.2f\n", b.host(9, iterations));
  std::printf("  WHILE body,               9 kernels, PDL      %7.2f\n",
              b.loop(9, 0, 0, iterations));
  b.dependent = false;
  std::printf("  WHILE body, SWITCH {9 kernels}                %7.2f\n",
              b.loop(0, 1, 9, iterations));
  std::printf("  WHILE body, 1 kernel, SWITCH {9 kernels}      %7.2f\n",
              b.loop(1, 1, 9, iterations));
  std::printf("  WHILE body, SWITCH {9}, SWITCH {9}            %7.2f\n",
              b.loop(0, 2, 9, iterations));
  return 0;
}

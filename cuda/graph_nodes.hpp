// Building a CUDA graph node by node: what a stream enqueues, captured into a graph after
// given nodes, and conditional nodes (WHILE, IF, SWITCH) with their empty bodies. Used by
// the step loop (step_loop.cu) and the launch-cost benchmark (profiling/graph_loop_cost.cu).
#pragma once

#include <cuda_runtime.h>

#include <functional>
#include <vector>

#include "cuda_check.hpp"

namespace mps::cuda {

// Appends what `work` enqueues on `stream` to `graph` after `after`; returns the new leaves.
inline std::vector<cudaGraphNode_t> capture_into(cudaGraph_t graph,
                                                 const std::vector<cudaGraphNode_t>& after,
                                                 cudaStream_t stream,
                                                 const std::function<void()>& work) {
  MPS_CUDA_CHECK(cudaStreamBeginCaptureToGraph(stream, graph, after.data(), nullptr, after.size(),
                                               cudaStreamCaptureModeThreadLocal));
  cudaGraph_t captured = nullptr;  // `graph` itself
  try {
    work();
  } catch (...) {
    cudaStreamEndCapture(stream, &captured);
    throw;
  }
  cudaStreamCaptureStatus status{};
  const cudaGraphNode_t* leaves = nullptr;
  std::size_t count = 0;
  MPS_CUDA_CHECK(
      cudaStreamGetCaptureInfo(stream, &status, nullptr, nullptr, &leaves, nullptr, &count));
  std::vector<cudaGraphNode_t> out(leaves, leaves + count);
  MPS_CUDA_CHECK(cudaStreamEndCapture(stream, &captured));
  return out;
}

// A conditional node of `graph` after `after`; its `size` bodies (empty graphs) in `bodies`.
inline cudaGraphNode_t add_conditional(cudaGraph_t graph, const std::vector<cudaGraphNode_t>& after,
                                       cudaGraphConditionalHandle handle,
                                       cudaGraphConditionalNodeType type, unsigned int size,
                                       cudaGraph_t* bodies) {
  cudaGraphNodeParams params{};
  params.type = cudaGraphNodeTypeConditional;
  params.conditional.handle = handle;
  params.conditional.type = type;
  params.conditional.size = size;
  cudaGraphNode_t node = nullptr;
  MPS_CUDA_CHECK(cudaGraphAddNode(&node, graph, after.data(), nullptr, after.size(), &params));
  for (unsigned int k = 0; k < size; ++k) bodies[k] = params.conditional.phGraph_out[k];
  return node;
}

}  // namespace mps::cuda

#include "step_loop.hpp"

#include <cmath>
#include <vector>

#include "graph_nodes.hpp"

namespace mps::cuda {
namespace {

// After a rebuild into `side`: the particles are there now, and the loop runs only if the
// list is whole.
__global__ void rebuilt_kernel(StepLoopState* s, int side, cudaGraphConditionalHandle loop) {
  s->side = side;
  s->due = 0;
  const ListFit f = s->fit;
  s->list_short =
      f.stats != nullptr && !ListFit::fits(f.stats, f.capacity, f.near_capacity, f.compact);
  cudaGraphSetConditional(loop, !s->list_short);
}

// finish_step after the stages, where no kernel of theirs did.
__global__ void finish_step_kernel(LoopEnd end) {
  finish_step(end, end.state->totals);
}

}  // namespace

bool StepLoop::supported() {
  int driver = 0;
  return cudaDriverGetVersion(&driver) == cudaSuccess && driver >= 12040 && CUDART_VERSION >= 12040;
}

StepLoop::StepLoop() {
  state_d_.resize(1);
  MPS_CUDA_CHECK(cudaMallocHost(&state_h_, sizeof(StepLoopState)));
}

StepLoop::~StepLoop() {
  for (auto& by_side : loops_)
    for (Loop& l : by_side)
      if (l.exec) cudaGraphExecDestroy(l.exec);
  cudaFreeHost(state_h_);
}

void StepLoop::run(StepLoopState& state, bool rebuild, const Key& key, cudaStream_t stream,
                   const Launches& launches) {
  Loop& loop = loops_[state.side][rebuild];
  if (loop.exec == nullptr || !(loop.key == key)) {
    capture(loop, state.side, rebuild, stream, launches);
    loop.key = key;
  }
  *state_h_ = state;
  state_d_.upload(state_h_, 1, stream);
  MPS_CUDA_CHECK(cudaGraphLaunch(loop.exec, stream));
  state_d_.download(state_h_, 1, stream);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
  state = *state_h_;
}

// [rebuild from `side`, rebuilt_kernel] -> WHILE { stages[, finish_step_kernel] }
void StepLoop::capture(Loop& loop, int side, bool rebuild, cudaStream_t stream,
                       const Launches& launches) {
  if (loop.exec) MPS_CUDA_CHECK(cudaGraphExecDestroy(loop.exec));
  loop.exec = nullptr;
  cudaGraph_t graph = nullptr;
  MPS_CUDA_CHECK(cudaGraphCreate(&graph, 0));
  try {
    cudaGraphConditionalHandle on{};
    MPS_CUDA_CHECK(cudaGraphConditionalHandleCreate(&on, graph, 1, cudaGraphCondAssignDefault));
    StepLoopState* s = state_d_.get();
    const int stages_side = rebuild && !launches.in_place ? 1 - side : side;
    std::vector<cudaGraphNode_t> leaves;
    if (rebuild)
      leaves = capture_into(graph, {}, stream, [&] {
        launches.rebuild(side);
        rebuilt_kernel<<<1, 1, 0, stream>>>(s, stages_side, on);
        MPS_CUDA_LAUNCHED("step loop: after the rebuild");
      });
    cudaGraph_t body = nullptr;
    add_conditional(graph, leaves, on, cudaGraphCondTypeWhile, 1, &body);
    capture_into(body, {}, stream, [&] {
      const LoopEnd end{s, on};
      if (launches.stages(stages_side, end)) return;
      finish_step_kernel<<<1, 1, 0, stream>>>(end);
      MPS_CUDA_LAUNCHED("step loop: finish the step");
    });
    MPS_CUDA_CHECK(cudaGraphInstantiate(&loop.exec, graph, 0));
  } catch (...) {
    cudaGraphDestroy(graph);
    loop.exec = nullptr;
    throw;
  }
  cudaGraphDestroy(graph);
}

}  // namespace mps::cuda

#include "stage_graph.hpp"

#include <nvtx3/nvToolsExt.h>

#include "cuda_check.hpp"

namespace mps::cuda {

StageTimer::StageTimer() {
  for (auto& pair : events_)
    for (cudaEvent_t& e : pair) MPS_CUDA_CHECK(cudaEventCreate(&e));
}

StageTimer::~StageTimer() {
  for (auto& pair : events_)
    for (cudaEvent_t e : pair) cudaEventDestroy(e);
}

// Inside a capture an event record must become a node of the graph to be timed.
void StageTimer::record(cudaEvent_t event, cudaStream_t stream) {
  if (capturing_)
    MPS_CUDA_CHECK(cudaEventRecordWithFlags(event, stream, cudaEventRecordExternal));
  else
    MPS_CUDA_CHECK(cudaEventRecord(event, stream));
}

void StageTimer::begin(Stage s, cudaStream_t stream) {
  nvtxRangePushA(stage_name(s));
  if (!enabled_) return;
  if (s == kSort) collect();  // the last step's events, before they are recorded again
  record(events_[s][0], stream);
}

void StageTimer::end(Stage s, cudaStream_t stream) {
  nvtxRangePop();
  if (!enabled_) return;
  record(events_[s][1], stream);
  pending_[s] = true;
}

void StageTimer::collect() {
  for (int s = 0; s < kNumStages; ++s) {
    if (!pending_[s]) continue;
    MPS_CUDA_CHECK(cudaEventSynchronize(events_[s][1]));
    float ms = 0;
    MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, events_[s][0], events_[s][1]));
    seconds_[s] += 1e-3 * ms;
    pending_[s] = false;
  }
}

StageGraph::~StageGraph() {
  if (exec_) cudaGraphExecDestroy(exec_);
}

bool StageGraph::launch(const Key& key, cudaStream_t stream, StageTimer& timer,
                        const std::function<void()>& record) {
  const bool captured = exec_ == nullptr || !(key_ == key);
  if (captured) capture(key, stream, timer, record);
  nvtxRangePushA("stages (CUDA graph)");
  MPS_CUDA_CHECK(cudaGraphLaunch(exec_, stream));
  nvtxRangePop();
  for (int s = 0; s < kNumStages; ++s)
    if (timed_[s]) timer.pending_[s] = true;
  return captured;
}

// A graph of the same nodes with other parameters (new sizes or pointers after a
// rebuild) updates the instantiated one in place, which costs less than instantiating.
void StageGraph::instantiate(cudaGraph_t captured) {
  if (exec_) {
    cudaGraphExecUpdateResultInfo info{};
    if (cudaGraphExecUpdate(exec_, captured, &info) == cudaSuccess) return;
    (void)cudaGetLastError();  // the update's refusal is not sticky
    MPS_CUDA_CHECK(cudaGraphExecDestroy(exec_));
    exec_ = nullptr;
  }
  MPS_CUDA_CHECK(cudaGraphInstantiate(&exec_, captured, 0));
}

void StageGraph::capture(const Key& key, cudaStream_t stream, StageTimer& timer,
                         const std::function<void()>& record) {
  const std::array<bool, kNumStages> pending = timer.pending_;
  timer.pending_.fill(false);
  MPS_CUDA_CHECK(cudaStreamBeginCapture(stream, cudaStreamCaptureModeThreadLocal));
  timer.capturing_ = true;
  cudaGraph_t captured = nullptr;
  try {
    record();
  } catch (...) {
    timer.capturing_ = false;
    cudaStreamEndCapture(stream, &captured);
    if (captured) cudaGraphDestroy(captured);
    timer.pending_ = pending;
    throw;
  }
  timer.capturing_ = false;
  MPS_CUDA_CHECK(cudaStreamEndCapture(stream, &captured));
  struct Destroy {
    cudaGraph_t g;
    ~Destroy() { cudaGraphDestroy(g); }
  } destroy{captured};
  instantiate(captured);
  key_ = key;
  timed_ = timer.pending_;
  timer.pending_ = pending;
}

}  // namespace mps::cuda

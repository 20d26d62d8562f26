// CUDA graphs of a step's stages and the stage timers. At 225k particles the stages
// after the sort cost about as much to launch as to run, so they are captured once
// and replayed; events recorded inside the capture become graph nodes, so the stage
// times survive the replay.
#pragma once

#include <cuda_runtime.h>

#include <array>
#include <functional>

#include "mps/solver.hpp"

namespace mps::cuda {

// GPU time per stage from pairs of CUDA events, read back one step late (the host
// never waits for a stage just launched), with NVTX ranges for Nsight Systems.
class StageTimer {
 public:
  StageTimer();
  ~StageTimer();
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

  // Disabled, begin and end only mark NVTX ranges: no events, nothing to read back.
  void enable(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }
  void begin(Stage s, cudaStream_t stream);
  void end(Stage s, cudaStream_t stream);
  // Adds the times of the stages recorded since the last call.
  void collect();
  const std::array<double, kNumStages>& seconds() {
    collect();
    return seconds_;
  }
  void reset() {
    collect();
    seconds_.fill(0);
  }

 private:
  friend class StageGraph;
  void record(cudaEvent_t event, cudaStream_t stream);
  cudaEvent_t events_[kNumStages][2] = {};
  std::array<bool, kNumStages> pending_{};
  std::array<double, kNumStages> seconds_{};
  bool capturing_ = false;
  bool enabled_ = true;
};

// One captured sequence of stages, replayed while the key it was captured with (device
// pointers, sizes, launch settings) stays the same.
class StageGraph {
 public:
  struct Key {
    const void* pos = nullptr;
    const void* list = nullptr;
    int n = 0, block = 0, batch = 0,
        variant = 0;                  // which kernels (launch_variant, the list builder)
    bool timed = false;               // the stage timer's events are nodes of the graph
    long layout = 0;                  // NeighbourSearch::layout(): the arrays' allocation
    const void* near_list = nullptr;  // the collision's short list, and its capacity
    int near_capacity = 0;
    // A decomposed step's segment (CudaBackend::run_segment): the halo's buffers and
    // sizes, and whether the stages split.
    std::array<const void*, 5> halo{};
    std::array<long, 3> halo_sizes{};
    bool operator==(const Key& o) const {  // nvcc compiles this header as C++17
      return pos == o.pos && list == o.list && n == o.n && block == o.block && batch == o.batch &&
             variant == o.variant && timed == o.timed && layout == o.layout &&
             near_list == o.near_list && near_capacity == o.near_capacity && halo == o.halo &&
             halo_sizes == o.halo_sizes;
    }
  };
  StageGraph() = default;
  ~StageGraph();
  StageGraph(const StageGraph&) = delete;
  StageGraph& operator=(const StageGraph&) = delete;

  // Replays the stages `record` launches, capturing them first when the key changed
  // (then true: `record` ran, its host code with it).
  bool launch(const Key& key, cudaStream_t stream, StageTimer& timer,
              const std::function<void()>& record);

 private:
  void capture(const Key& key, cudaStream_t stream, StageTimer& timer,
               const std::function<void()>& record);
  void instantiate(cudaGraph_t captured);
  cudaGraphExec_t exec_ = nullptr;
  Key key_;
  std::array<bool, kNumStages> timed_{};  // the stages whose events it records
};

}  // namespace mps::cuda

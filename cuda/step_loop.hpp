// Steps that run on the GPU with no host round trip between them. A CUDA graph loops (a
// WHILE node) over a step's stages; the last block of the step's reducing kernel (or a
// one-thread kernel after the stages where none takes it) does what the host does after
// a step: advances the time, takes the next dt from the step's largest speed (Proc 6,
// physics/time_step.hpp), runs the list's rebuild check and decides whether to go on. The loop ends
// where a rebuild is due; the host then launches the graph that rebuilds first (sort, list: the
// rebuild graph's launches) and loops on from there. A rebuild stays outside the loop's body
// because conditional nodes inside it cost 5-17 us each on an H100 (profiling/RESULTS.md), more
// than the host's round trip they would save; so the GPU goes back to the host once a rebuild, not
// once a step.
#pragma once

#include <cuda_runtime.h>

#include <functional>

#include "device_buffer.hpp"
#include "neighbour_list.hpp"
#include "physics/time_step.hpp"
#include "stage_graph.hpp"

namespace mps::cuda {

// The loop's state in device memory: set by the host before a launch, carried from step
// to step by the loop's kernels, and read back after.
struct StepLoopState {
  // Where the steps stop: time reaches `until`, `budget` steps have run, or a step's
  // largest fluid speed is above fault_speed or not finite.
  double until = 0, fault_speed = 0;
  long long budget = 0;
  // What the loop's kernels read.
  TimeStepLimits limits;
  double skin = 0;      // NeighbourSearch::skin(): the rebuild check's
  int keeps_order = 0;  // 0: the engine sorts every step
  ListFit fit;          // a rebuild's list, checked before its stages
  const unsigned int* totals =
      nullptr;                // the step's reductions (StepReductions: speed^2, disp^2, inactive)
  double* step_dt = nullptr;  // the stages' dt on the device
  // Carried from step to step.
  double time = 0, dt = 0, displacement = 0;
  long long steps = 0;
  real speed = 0;
  unsigned int inactive = 0;
  int side = 0;        // the ping-pong side the particles are on
  int due = 0;         // the next step rebuilds first: the loop stopped before it
  int list_short = 0;  // the rebuild's list came out short: stopped before the step's stages
  int fault = 0;       // the last step's speed stopped the loop
};

// Where a loop's step ends: its state and the WHILE node's condition, for the kernel that
// finishes the step (finish_step).
struct LoopEnd {
  StepLoopState* state = nullptr;
  cudaGraphConditionalHandle loop{};
  __host__ __device__ bool on() const { return state != nullptr; }
};

#if defined(__CUDACC__)
// What Solver::step does after the stages, on the same numbers in the same order, from the
// step's totals (StepReductions: speed^2 bits, displacement^2 bits, inactive); the loop
// goes on unless the next step rebuilds. One thread runs it.
__device__ inline void finish_step(const LoopEnd& end, const unsigned int* totals) {
  StepLoopState* s = end.state;
  const real speed = real(sqrt(double(__uint_as_float(totals[0]))));
  s->displacement = sqrt(double(__uint_as_float(totals[1])));
  s->inactive = totals[2];
  s->time = s->time + s->dt;
  ++s->steps;
  s->speed = speed;
  s->fault = !(isfinite(speed) && double(speed) <= s->fault_speed);
  const double dt = next_dt(s->limits, speed);
  s->dt = dt;
  *s->step_dt = dt;
  s->due = !s->keeps_order || rebuild_needed(s->displacement, double(speed), dt, s->skin);
  cudaGraphSetConditional(end.loop,
                          !s->fault && !s->due && s->time < s->until && s->steps < s->budget);
}
#endif

class StepLoop {
 public:
  // What a loop's captured launches depend on: its stages, and the rebuild before them
  // (an empty key where there is none).
  struct Key {
    StageGraph::Key stages, rebuild;
    bool operator==(const Key& o) const { return stages == o.stages && rebuild == o.rebuild; }
  };
  // The launches of a rebuild from `side` into the other (into itself where in_place),
  // and of the stages on `side`, which return whether their last kernel finished the step
  // at `end` (finish_step) or left that to the loop.
  struct Launches {
    std::function<void(int side)> rebuild;
    std::function<bool(int side, const LoopEnd& end)> stages;
    bool in_place = false;
  };
  // Whether this runtime and driver run graphs with WHILE nodes set from kernels (12.4).
  static bool supported();

  StepLoop();
  ~StepLoop();
  StepLoop(const StepLoop&) = delete;
  StepLoop& operator=(const StepLoop&) = delete;

  // Runs state's steps on `stream` from the particles on state.side, rebuilding first
  // (into the other side, or in place) where `rebuild`, and waits for them; state comes back as the
  // loop left it. Captures the launches first where the key changed.
  void run(StepLoopState& state, bool rebuild, const Key& key, cudaStream_t stream,
           const Launches& launches);

 private:
  struct Loop {
    cudaGraphExec_t exec = nullptr;
    Key key;
  };
  void capture(Loop& loop, int side, bool rebuild, cudaStream_t stream, const Launches& launches);
  Loop loops_[2][2];  // by the side it starts from, and whether it rebuilds first
  DeviceBuffer<StepLoopState> state_d_;
  StepLoopState* state_h_ = nullptr;  // pinned
};

}  // namespace mps::cuda

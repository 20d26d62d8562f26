// The CUDA backend: every stage on the GPU, particle data resident in device memory;
// the host sees it only for output, diagnostics and checkpoints.
#pragma once

#include <cuda_runtime.h>

#include <memory>

#include "device_buffer.hpp"
#include "mps/solver.hpp"
#include "neighbour_engines.cuh"
#include "neighbour_list.hpp"
#include "sort_by_bucket.hpp"
#include "stages.hpp"

namespace mps::cuda {

EngineConfig engine_config(const SolverOptions& options);

class CudaSolver : public Solver {
 public:
  CudaSolver(const Case& c, const SolverOptions& options);
  ~CudaSolver() override;

  const ParticleSet& host_particles() override;
  void load_state(const ParticleSet& particles, double time, long step, double dt) override;
  void neighbour_pass(Stage stage) override;
  const std::vector<Vec3>& host_accel() override;
  const std::vector<real>& host_min_pressure() override;
  std::string backend_name() const override;
  // Host staging for the domain decomposition's hooks.
  void pull_host() override { host_particles(); }
  void push_host(bool resized) override;

  // For benchmarks: the stream every stage runs on, and the engine in use.
  cudaStream_t stream() const { return stream_; }
  void set_engine(const EngineConfig& cfg);
  const EngineConfig& engine() const { return cfg_; }
  // The list engine's list for the current order (built if the last sort made it stale).
  void ensure_list();
  // Sorts (with list builds) since construction: the list engine sorts only when a
  // particle may have moved half the skin.
  long sort_count() const { return sort_count_; }

 protected:
  void sort_by_bucket() override;
  void viscosity_and_predict() override;
  void collision() override;
  void density_and_pressure() override;
  void min_pressure() override;
  void gradient_and_correct() override;
  real max_fluid_speed() override;
  void stage_begin(Stage s) override;
  void stage_end(Stage s) override;
  void request_sort() override { needs_sort_ = true; }
  void run_stages() override;

 private:
  // A captured run_stages(), valid while the pointers and launch settings it was
  // captured with stay the same.
  struct GraphKey {
    const void* pos = nullptr;
    const void* list = nullptr;
    int n = 0, block = 0, batch = 0;
    Engine engine = Engine::kThread;
    bool operator==(const GraphKey& o) const {  // nvcc compiles this header as C++17
      return pos == o.pos && list == o.list && n == o.n && block == o.block && batch == o.batch &&
             engine == o.engine;
    }
  };
  struct StageGraph {
    cudaGraphExec_t exec = nullptr;
    GraphKey key;
    bool stages[kNumStages] = {};  // the stages it records events for
  };
  struct Arrays {
    DeviceBuffer<Vec3> pos, vel;
    DeviceBuffer<real> pressure;
    DeviceBuffer<std::int8_t> type;
    DeviceBuffer<std::int64_t> id;
    DeviceBuffer<Vec4> pos4;
    void resize(std::size_t n);
  };
  void capture(StageGraph& graph, const GraphKey& key);
  void record(cudaEvent_t event);
  void upload_state();
  void transfer(bool to_device);
  void collect_stage_times();
  void upload_dt();
  StageArgs args();
  DeviceBuckets device_buckets();
  ParticleView device_view();
  bool uses_list() const { return cfg_.engine == Engine::kList; }

  cudaStream_t stream_ = nullptr;
  EngineConfig cfg_;
  Arrays arrays_[2];  // ping-pong: the sort gathers from one into the other
  int current_ = 0;
  DeviceBuffer<Vec3> accel_d_;
  DeviceBuffer<real> density_d_, min_pressure_d_;
  DeviceBuffer<int> neighbours_d_;
  DeviceBuffer<double> dt_d_;
  DeviceBuffer<unsigned int> reductions_d_;
  std::unique_ptr<BucketSorter> sorter_;
  // List engine: positions at the last sort, the list, and when to sort again.
  NeighbourList list_;
  DeviceBuffer<Vec4> sorted_pos_d_;
  real list_skin_ = 0;  // [m] the bucket side less the largest radius
  bool needs_sort_ = true, list_stale_ = true, sorted_pos_valid_ = false;
  long sort_count_ = 0;
  // Pinned host scalars for the asynchronous copies of dt and the step's reductions.
  double* h_dt_ = nullptr;
  // Mapped: speed^2 bits, displacement^2 bits, inactive count (step_reductions.cuh).
  unsigned int* h_reductions_ = nullptr;
  unsigned int* d_reductions_out_ = nullptr;  // the same memory, as the device sees it
  cudaEvent_t stage_events_[kNumStages][2] = {};
  StageGraph graphs_[2];  // one per ping-pong side
  bool use_graphs_ = true, capturing_ = false;
  bool stage_pending_[kNumStages] = {};
};

}  // namespace mps::cuda

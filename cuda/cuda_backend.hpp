// The CUDA backend: every stage on the GPU, particle data resident in device memory;
// the host sees it only for output, diagnostics and checkpoints. Its parts: the device
// particles (device_particles.hpp), the neighbour search (neighbour_search.hpp), the
// stage graphs and timers (stage_graph.hpp) and one launcher per stage (stages.hpp).
#pragma once

#include <memory>
#include <stdexcept>
#include <vector>

#include <cuda_runtime.h>

#include "device_particles.hpp"
#include "neighbour_search.hpp"
#include "output_copy.hpp"
#include "solver/step_backend.hpp"
#include "stage_graph.hpp"
#include "stages.hpp"
#include "step_loop.hpp"

namespace mps::cuda {

// The engine table's entry for the options, with their block size.
EngineConfig engine_config(const SolverOptions& options);

class CudaBackend final : public StepBackend {
 public:
  CudaBackend(const StepContext& context, ParticleSet particles, const SolverOptions& options);
  ~CudaBackend() override;

  std::string name() const override;
  void set_options(const SolverOptions& options) override;

  void sort_by_bucket() override;
  void request_rebuild() override { search_.request_rebuild(); }
  void move_solids(const RigidSteps& steps) override;
  void viscosity_and_predict(double dt, StagePart part) override;
  void collision(double dt, StagePart part) override;
  void density_and_pressure(double dt, StagePart part) override;
  void wall_pressure(StagePart part) override;
  void min_pressure() override;
  void gradient_and_correct(double dt, StagePart part) override;
  void shift() override;
  void smooth_output_pressure() override;
  real max_fluid_speed() override;
  void plan_next_step(double dt, real max_speed) override;
  long active_count() const override { return active_; }
  long rebuild_count() const override { return search_.sort_count(); }

  void run_stages(const std::function<void()>& stages, double dt, bool replayable) override;
  void run_segment(int segment, double dt, const std::function<void()>& queue) override;
  long replayed_segments() const override { return replayed_segments_; }
  // Several steps in one graph launch (step_loop.hpp): with graphs on, no stage events,
  // and SolverOptions::steps_on_gpu.
  std::string host_steps_reason() const override;
  StepsRun run_steps(const StepRun& run, const std::function<void()>& stages) override;
  void stage_begin(Stage s) override { timer_.begin(s, stream_); }
  void stage_end(Stage s) override { timer_.end(s, stream_); }
  const std::array<double, kNumStages>& stage_seconds() override { return timer_.seconds(); }
  void reset_stage_seconds() override { timer_.reset(); }

  void neighbour_pass(Stage stage) override;
  const std::vector<Vec3>& host_accel() override;
  const std::vector<real>& host_min_pressure() override;

  const ParticleSet& host_particles() override;
  ParticleSet& local_particles() override { return host_; }
  void pull_host() override { host_particles(); }
  std::shared_ptr<ParticleCopy> copy_particles() override;
  void push_host(bool resized) override;

  bool rebuild_due() const override { return search_.due(cfg_); }
  const std::vector<std::int64_t>& local_ids() override;
  void set_halo_slots(const HaloSlots& slots) override;
  bool state_on_device() const override { return true; }
  // The engines with a thread (or a few lanes) per particle compute the sent slots alone:
  // the others' blocks stage whole buckets, so a part would cost a whole pass.
  bool splits_stages() const override {
    return cfg_.engine == Engine::kList || cfg_.engine == Engine::kThread;
  }
  long split_parts() const override { return split_parts_; }
  void pack_halo_values(HaloFields fields, HaloMemory memory) override;
  HaloBuffers packed_halo_values() override;
  void unpack_halo_values(HaloFields fields, HaloMemory memory) override;
  // The rebuild of a decomposed run on the device (cuda/particle_exchange.cu).
  PeerRecords take_for_peers(ExchangeKind kind, const ExchangeBoxes& boxes) override;
  void add_records(ExchangeKind kind, const std::vector<unsigned char>& records) override;
  void remove_ids(const std::vector<std::int64_t>& sorted_ids) override;

  // For benchmarks: the stream every stage runs on, the engine in use, the list for
  // the current order, and the sorts (with list builds) since construction.
  cudaStream_t stream() const { return stream_; }
  void set_engine(const EngineConfig& cfg);
  const EngineConfig& engine() const { return cfg_; }
  void ensure_list() { search_.ensure_list(device_view(), cfg_, stream_); }
  long sort_count() const { return search_.sort_count(); }
  // For benchmarks and tests: the grid, the current device particles and the ping-pong
  // side the next sort gathers into (free until then).
  const BucketGrid& grid() const { return grid_; }
  const NeighbourSearch& search() const { return search_; }
  NeighbourSearch& search() { return search_; }
  DeviceParticles& device_particles() { return arrays_[current_]; }
  DeviceParticles& spare_particles();

 private:
  void upload_state();
  void keep_only(int kept);
  void particles_resized(std::size_t n);
  void upload_dt(double dt);
  // What the stages captured on `side` of the ping-pong depend on; a segment's also on
  // the halo's slots and buffers.
  StageGraph::Key stages_key(int side);
  StageGraph::Key segment_key();
  bool splits_now() const;
  StageArgs args();
  StageArgs args(StagePart part);
  // The part a stage computes now (`part`, or kAll in kSent and nothing in kRest where
  // the sent slots cannot be computed alone); false: nothing.
  bool part_now(StagePart& part, bool splittable);
  // After a stage's pass over `part`: its per-particle update once the pass is whole; a
  // kSent part leaves it (`deferred`) to kRest, and the halo's pack applies it meanwhile.
  template <class Update>
  void finish_part(StagePart part, DeferredUpdate deferred, Update&& update);
  ParticleView device_view();
  int n() const { return int(host_.size()); }

  const StageConstants& k_;
  const BucketGrid& grid_;
  Scheme scheme_;
  GradientForm gradient_form_;
  GradientCorrection gradient_correction_;
  bool shifting_;     // the shift, not the correction, is the step's last move
  bool solids_move_;  // the case has [[motion]]s: the wall pressure reads moving_d_
  bool collision_;    // the step has the collision stage (physics.collision)
  cudaStream_t stream_ = nullptr;
  EngineConfig cfg_;
  bool use_graphs_ = true;
  bool steps_on_gpu_ = true;   // SolverOptions::steps_on_gpu
  bool dt_on_device_ = false;  // capturing for the step loop, which sets dt on the device
  LoopEnd loop_end_;           // the same capture's step end, for reductions()
  bool loop_end_taken_ = false;
  bool halo_ = false;  // decomposed: halo slots set, exchanges between stages
  // Where the step's collision stands: its velocities applied; in accel, for the density
  // pass to take; to be computed by the density pass; in accel, for the gradient pass.
  enum class Collided { kApplied, kInAccel, kToCompute, kInGradient };
  Collided collided_ = Collided::kApplied;
  void take_collided();
  // SolverOptions::one_copy, or two copies do not fit: arrays_[1] stays empty and the
  // sort gathers into arrays_[0] field by field.
  bool one_copy_ = false;
  int sorted_side(int from) const { return one_copy_ ? from : 1 - from; }
  ParticleSet host_;  // staging for downloads and the decomposition's hooks
  std::vector<Vec3> host_accel_;
  std::vector<real> host_min_pressure_;
  DeviceParticles arrays_[2];  // ping-pong: the sort gathers from one into the other
  int current_ = 0;
  DeviceBuffer<Vec3> accel_d_;
  DeviceBuffer<real> min_pressure_d_;
  DeviceBuffer<double> dt_d_;
  DeviceBuffer<double> zero_dt_d_;     // the output's density pass advances nothing
  DeviceBuffer<RigidSteps> moving_d_;  // the moving solids' last step (set by move_solids)
  DeviceBuffer<unsigned int> reductions_d_;
  // A decomposed run's halo: ids in the device order, the slots, the packed values on
  // the device and their pinned host copies (HaloMemory::kHost).
  std::vector<std::int64_t> ids_;
  HaloLists<DeviceBuffer<int>> slots_d_;
  DeviceBuffer<real> sent_values_d_, received_values_d_;
  PinnedBuffer<real> sent_values_h_, received_values_h_;
  // The split stages (StagePart): 1 for each sent slot of the order after sort number
  // flags_sort_; the update the last kSent part left; the pack's end and its memory.
  DeviceBuffer<unsigned char> sent_flags_d_;
  long flags_sort_ = -1;
  long split_parts_ = 0;
  DeferredUpdate deferred_ = DeferredUpdate::kNone;
  cudaEvent_t packed_ = nullptr;
  HaloMemory packed_memory_ = HaloMemory::kHost;
  // Its rebuild on the device: the peers' boxes, selected indices, packed records, ids.
  DeviceBuffer<CellBox> peer_boxes_d_;
  DeviceBuffer<int> exchange_index_d_;
  DeviceBuffer<unsigned char> records_d_;
  DeviceBuffer<std::int64_t> ids_d_;
  // The step's reductions; in a capture for the step loop, the step's end with them (once a
  // step: the kernel that takes it is the step's last).
  StepReductions reductions() {
    StepReductions r{reductions_d_.get(), d_reductions_out_, loop_end_, !solids_move_};
    loop_end_taken_ = loop_end_taken_ || loop_end_.on();
    return r;
  }
  NeighbourSearch search_;
  // Pinned host dt, copied to the device by the step's first node.
  double* h_dt_ = nullptr;
  // Mapped: speed^2 bits, displacement^2 bits, inactive count (step_reductions.cuh).
  unsigned int* h_reductions_ = nullptr;
  unsigned int* d_reductions_out_ = nullptr;  // the same memory, as the device sees it
  double max_displacement_ = 0;
  long active_ = 0;
  StageTimer timer_;
  StageGraph graphs_[2];          // the stages, one per ping-pong side
  StageGraph rebuild_graphs_[2];  // the rebuild from each side into the other
  // A decomposed step's segments on each side (run_segment), with the split parts and
  // the dt uploads each one's capture made (a replay makes them again).
  struct Segment {
    StageGraph graph;
    long parts = 0;
    bool uploads_dt = false;
  };
  std::vector<std::unique_ptr<Segment>> segments_[2];
  long dt_uploads_ = 0, replayed_segments_ = 0;
  OutputStaging output_;  // snapshots' copies on a side stream
  StepLoop loop_;         // several steps a launch
};

}  // namespace mps::cuda

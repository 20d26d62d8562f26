// What the step sequence (src/solver/solver.cpp) needs of a backend: the stages of one
// MPS step under the same names on every backend (Ginkgo style), each backend owning
// only its own storage. The CPU backend is the reference every other one is tested
// against.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "mps/solver.hpp"
#include "physics/halo_values.hpp"
#include "physics/rigid_motion.hpp"
#include "physics/time_step.hpp"
#include "solver/particle_exchange.hpp"

namespace mps {

class BucketGrid;

// What every backend shares with its solver: the physics and the bucket grid (whose
// ranges a backend may fill). They outlive the backend.
struct StepContext {
  const PhysicsParams& params;
  const StageConstants& k;
  BucketGrid& grid;
};

// Steps a backend runs by itself, with no host round trip between them (the CUDA graph
// that loops on the GPU, cuda/step_loop.hpp): where they start and where they stop.
struct StepRun {
  double time = 0, dt = 0;  // the solver's now, and the first step's dt
  double until = 0;         // steps while the time is below this
  long budget = 0;          // and fewer than this many have run
  double fault_speed = 0;   // stops after a step whose largest fluid speed is above or not finite
  TimeStepLimits limits;    // Proc 6
};
// Where they stopped: the steps run, the time, the next dt and the last step's largest
// fluid speed.
struct StepsRun {
  long steps = 0;
  double time = 0, dt = 0;
  real speed = 0;
};

// Which particles a neighbour stage computes. A decomposed run computes a stage whose
// values the peers read in two parts, so that those values travel while the rest
// computes (Solver::run_stages): kSent, at least the particles of the sent slots
// (set_halo_slots), then kRest, whatever kSent left. A backend that cannot compute the
// sent slots alone does the whole stage in kSent and nothing in kRest.
enum class StagePart { kAll, kSent, kRest };

class StepBackend {
 public:
  virtual ~StepBackend() = default;
  virtual std::string name() const = 0;
  virtual void set_options(const SolverOptions& options) = 0;

  // Proc 1, the neighbour search: re-orders by bucket (a backend that keeps its order
  // and lists over several steps does so only when its rebuild check asks for it).
  virtual void sort_by_bucket() = 0;
  // The next sort_by_bucket() sorts and rebuilds whatever the rebuild check says.
  virtual void request_rebuild() = 0;
  // An engine that sorts only when due reads buckets built from the positions of the last
  // sort: those positions (NaN where a particle was sorted as inactive), so that a
  // checkpoint need not be a rebuild point; empty where the engine has none to keep.
  virtual std::vector<Vec3> last_sort_positions() const { return {}; }
  // A restart's: the next sort_by_bucket() takes its buckets from these positions (the
  // particles are in that sort's order), as the run that wrote them did.
  virtual void restore_last_sort(std::vector<Vec3> /*positions*/) {}
  // Moves the wall and dummy particles of the moving bodies (before the sort).
  virtual void move_solids(const RigidSteps& steps) = 0;
  // Proc 2 to Proc 5 at the step's dt; the stages whose results a decomposed run's
  // peers read come in parts (StagePart).
  virtual void viscosity_and_predict(double dt, StagePart part) = 0;
  virtual void collision(double dt, StagePart part) = 0;
  // dt: the step's, by which the continuity density model advances the compression (0:
  // the pressures of the current state, for output).
  virtual void density_and_pressure(double dt, StagePart part) = 0;
  // After the density (physics.wall_pressure = "extrapolated"): wall and dummy pressures
  // from the fluid's (physics/wall_pressure.hpp).
  virtual void wall_pressure(StagePart part) = 0;
  virtual void min_pressure() = 0;
  virtual void gradient_and_correct(double dt, StagePart part) = 0;
  // Particle shifting after the corrector (physics.shifting; docs/physics.md section 10).
  virtual void shift() = 0;
  // Output only (output.pressure = "smoothed"): fluid pressures replaced by their
  // neighbours' kernel-weighted mean; the next step recomputes the raw field.
  virtual void smooth_output_pressure() = 0;
  // Largest fluid speed after the step (infinite if any state is not finite).
  virtual real max_fluid_speed() = 0;
  // After Proc 6: the coming step's dt and the speed it came from (the rebuild check).
  virtual void plan_next_step(double /*dt*/, real /*max_speed*/) {}
  virtual long active_count() const = 0;
  // Sorts by bucket (with the rebuild of what the engine reads) since construction.
  virtual long rebuild_count() const = 0;

  // Runs a step's stages after the sort; a backend may record them once and replay
  // them (CUDA graphs) while `replayable` (no host hooks between the stages).
  virtual void run_stages(const std::function<void()>& stages, double /*dt*/, bool /*replayable*/) {
    stages();
  }
  // With hooks (a decomposed step): the launches between two of the host's waits, number
  // `segment` of the step (a stage's parts and the pack behind its sent part). They only
  // queue work, so a backend may record them once and replay them (CUDA graphs) until
  // its arrays, sizes or halo slots change; `dt` is the step's.
  virtual void run_segment(int /*segment*/, double /*dt*/, const std::function<void()>& queue) {
    queue();
  }
  // The segments replayed without their host code since construction.
  virtual long replayed_segments() const { return 0; }
  // Why run_steps() cannot run the steps' sort, stages (`stages`, as run_stages takes
  // them, with no hooks) and Proc 6 without the host (no moving solids); "" where it can.
  virtual std::string host_steps_reason() const { return "the backend steps from the host"; }
  virtual StepsRun run_steps(const StepRun& /*run*/, const std::function<void()>& /*stages*/) {
    return {};
  }
  virtual void stage_begin(Stage s) = 0;
  virtual void stage_end(Stage s) = 0;
  virtual const std::array<double, kNumStages>& stage_seconds() = 0;
  virtual void reset_stage_seconds() = 0;

  // One neighbour stage alone (tests and benchmarks), raw result as Solver documents.
  virtual void neighbour_pass(Stage stage) = 0;
  virtual const std::vector<Vec3>& host_accel() = 0;
  virtual const std::vector<real>& host_min_pressure() = 0;

  // The state on the host, current after host_particles() or pull_host(); a hook that
  // changes local_particles() calls push_host() after.
  virtual const ParticleSet& host_particles() = 0;
  virtual ParticleSet& local_particles() = 0;
  virtual void pull_host() = 0;
  virtual void push_host(bool resized) = 0;
  // host_particles() as a copy for output (include/mps/solver.hpp); a backend whose
  // state lives elsewhere may deliver it while the next steps run.
  virtual std::shared_ptr<ParticleCopy> copy_particles() { return ready_copy(host_particles()); }

  // A decomposed run's halo without the whole state on the host (src/mpi): whether the
  // next sort_by_bucket() re-orders (the halo is rebuilt with it), the particle ids in
  // the current order, the slots whose values go to the peers and those the peers'
  // values go into (HaloSlots), kept until set anew.
  virtual bool rebuild_due() const = 0;
  virtual const std::vector<std::int64_t>& local_ids() = 0;
  virtual void set_halo_slots(const HaloSlots& slots) = 0;
  // Whether the state lives in device memory, which a CUDA-aware MPI library can send
  // from and receive into (HaloMemory::kDevice).
  virtual bool state_on_device() const { return false; }
  // Whether kSent computes the sent slots alone (StagePart), with the rest left to kRest.
  virtual bool splits_stages() const { return false; }
  // The kSent parts that computed the sent slots alone, since construction.
  virtual long split_parts() const { return 0; }
  // A refresh: pack_halo_values packs the sent slots' values (physics/halo_values.hpp:
  // HaloSlots::sent_for(fields))
  // into buffers in `memory`, as the last stage leaves them once whole (after its kSent
  // part too); a backend may finish the pack while it computes on. packed_halo_values()
  // waits for it and returns the buffers ready for MPI: the peers' values go into
  // `received`, which unpack_halo_values then writes into the received slots, after
  // whatever the backend was given to compute in between.
  virtual void pack_halo_values(HaloFields fields, HaloMemory memory) = 0;
  virtual HaloBuffers packed_halo_values() = 0;
  virtual void unpack_halo_values(HaloFields fields, HaloMemory memory) = 0;
  // The same run's rebuild where the state lives (solver/particle_exchange.hpp): only
  // the particles bound for the peers leave, as packed records. Here on the host arrays;
  // the GPU overrides them.
  virtual PeerRecords take_for_peers(ExchangeKind kind, const ExchangeBoxes& boxes) {
    pull_host();
    PeerRecords out = mps::take_for_peers(local_particles(), kind, boxes);
    if (kind == ExchangeKind::kMigrate) push_host(true);
    return out;
  }
  virtual void add_records(ExchangeKind kind, const std::vector<unsigned char>& records) {
    pull_host();
    mps::add_records(local_particles(), kind, records);
    push_host(true);
  }
  virtual void remove_ids(const std::vector<std::int64_t>& sorted_ids) {
    pull_host();
    mps::remove_ids(local_particles(), sorted_ids);
    push_host(true);
  }
};

// The CPU (OpenMP) backend, src/cpu/cpu_backend.cpp.
std::unique_ptr<StepBackend> make_cpu_backend(const StepContext& context, ParticleSet particles,
                                              const SolverOptions& options);
// The CUDA backend, cuda/cuda_backend.cu; throws std::runtime_error without a GPU, with
// too little GPU memory, or in a build without CUDA (src/backends.cpp).
std::unique_ptr<StepBackend> make_cuda_backend(const StepContext& context, ParticleSet particles,
                                               const SolverOptions& options);

}  // namespace mps

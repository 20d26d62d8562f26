// The explicit MPS solver: the step sequence (the paper's Proc 1 to Proc 6) written
// once, over a backend that owns the particle storage and runs the stages (the OpenMP
// CPU path in src/cpu, the CUDA path in cuda/).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/particles.hpp"
#include "mps/stage_constants.hpp"

namespace mps {

enum class Schedule { kStatic, kDynamic, kGuided };
enum class Backend { kCpu, kCuda };

struct SolverOptions {
  int threads = 0;  // 0: all OpenMP threads
  Schedule schedule = Schedule::kDynamic;
  int chunk = 1;
  int block_size = 0;       // CUDA: 0 = the engine's default
  std::string engine;       // "" = the backend's default (src/solver/engine_table.hpp)
  bool cuda_graphs = true;  // CUDA: replay the stages of a step as one graph
  // CUDA: time every stage with events (--profile-stages). Off by default: the events and
  // their read-back cost each step. The CPU's stage clocks cost nothing and always run.
  bool profile_stages = false;
  // CUDA: run many steps in one graph launch that loops on the GPU, where nothing needs
  // the host between steps (no MPI hooks, no moving solids, no stage events); false:
  // every step from the host (--host-steps).
  bool steps_on_gpu = true;
  // CUDA: one copy of the particle fields, the sort gathering them one at a time in place
  // (about 60 bytes a particle less, a slower rebuild); chosen by itself where two copies
  // do not fit the GPU (--one-copy).
  bool one_copy = false;
};

// A copy of the particles taken for output at one step. It is complete once get()
// returns, and the solver may step on meanwhile: the GPU copies on a side stream into
// pinned memory, so a snapshot holds the GPU up for one device-to-device copy, not for
// the transfer. get() blocks until the copy is on the host and may be called from any
// thread, any number of times.
class ParticleCopy {
 public:
  virtual ~ParticleCopy() = default;
  virtual std::shared_ptr<const ParticleSet> get() = 0;
};
// A copy that is complete already (the CPU's, or particles gathered from the ranks).
std::shared_ptr<ParticleCopy> ready_copy(ParticleSet particles);

class Solver;
class BucketGrid;
class StepBackend;
struct StepContext;
// Builds a backend's storage and stages over a solver's grid and constants.
using BackendFactory = std::unique_ptr<StepBackend> (*)(const StepContext& context,
                                                        ParticleSet particles,
                                                        const SolverOptions& options);

// Points inside a step where a domain decomposition exchanges data (src/mpi). A hook
// reads and writes the particle arrays on the host (pull_host() first, push_host()
// after) or only the halo's values through the backend (src/mpi/halo_exchange.hpp).
struct StepHooks {
  enum Point {
    kStepBegin,          // before the sort: migrate and rebuild the halo, or refresh it
    kAfterSort,          // the step's order is final (the halo's slots in it)
    kAfterPredict,       // halo positions and velocities before collision / density
    kAfterCollision,     // halo positions and velocities before density (physics.collision)
    kAfterDensity,       // halo pressures (and number densities) before the gradient
    kAfterWallPressure,  // halo walls' extrapolated pressures before the gradient
    kAfterCorrect,       // halo positions and velocities after the corrector, where the
                         // hooks overlap it with the gradient's rest (else at kStepBegin)
  };
  virtual ~StepHooks() = default;
  virtual void at(Point point, Solver& solver) = 0;
  // Whether the refreshes after the stages (kAfterPredict to kAfterCorrect) come in
  // halves around the rest of the stage: send() once the stage's sent slots are computed
  // (StagePart::kSent), receive() after the rest. Otherwise at() after the whole stage.
  // send() only queues the backend's pack (pack_halo_values): a backend may record it
  // with the stage's parts once and replay them without calling it again.
  virtual bool overlaps() const { return false; }
  virtual void send(Point /*point*/, Solver& /*solver*/) {}
  virtual void receive(Point point, Solver& solver) { at(point, solver); }
  // Global reductions (dt and diagnostics); one rank: the value itself.
  virtual double global_max(double local) { return local; }
};

// Where a solver starts: a fresh case (dt 0: from the initial speeds) or a checkpoint.
struct SolverStart {
  double time = 0;
  long step = 0;
  double dt = 0;
  // The last sort's positions, where the checkpoint kept them (Solver::last_sort_positions).
  std::vector<Vec3> last_sort_positions;
};

// Seconds spent per stage since the last reset (wall clock on the CPU, GPU time on CUDA).
enum Stage {
  kSort,
  kViscosity,
  kCollision,
  kDensity,
  kWallPressure,  // physics.wall_pressure = "extrapolated" only
  kMinPressure,
  kGradient,
  kShift,
  kSpeed,
  kNumStages
};
const char* stage_name(int stage);

class Solver {
 public:
  // The CPU backend on the case's particles.
  Solver(const Case& c, const SolverOptions& options);
  // Any backend (make_solver picks it by name).
  Solver(BackendFactory make_backend, const PhysicsParams& params, ParticleSet particles,
         const SolverOptions& options, const SolverStart& start = {});
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  // One explicit MPS step (Proc 1 to Proc 5), then the next dt (Proc 6).
  void step();
  // Steps while time() < until and fewer than max_steps have run, and stops after a step
  // whose largest fluid speed is above fault_speed or not finite; returns the steps run.
  // Where steps_on_gpu() they run in one launch with no host round trip between them,
  // to the same state bit for bit as step() by step().
  long advance(double until, long max_steps, double fault_speed);
  bool steps_on_gpu() const;
  // Why the steps launch one by one from the host; "" where steps_on_gpu().
  std::string host_steps_reason() const;
  // Number density and pressure at the current positions (initial and output states).
  void update_output_fields();
  // The current state on the host, in the solver's (bucket) order.
  const ParticleSet& host_particles();
  // The same, as a copy that arrives while the solver steps on (output).
  std::shared_ptr<ParticleCopy> copy_particles();
  // Test and benchmark hooks. sort() re-orders the particles by bucket; neighbour_pass()
  // runs one neighbour stage alone on the current state and leaves its raw result in
  // accel (viscosity: the Laplacian term; collision: the velocity after collision;
  // gradient: -grad P / rho; shift: the particle shift), number_density + pressure, or
  // min_pressure.
  void sort();
  void neighbour_pass(Stage stage);
  const std::vector<Vec3>& host_accel();
  const std::vector<real>& host_min_pressure();
  // The next step sorts and rebuilds its neighbour structures whatever the rebuild
  // check says: checkpoints are rebuild points, so a restart continues bit for bit.
  void request_rebuild();
  // Where the engine sorts only when due (CPU simd-kept): the positions its buckets were
  // built from, which a checkpoint keeps instead of being a rebuild point; else empty.
  std::vector<Vec3> last_sort_positions() const;

  // Domain decomposition: the hooks are called inside step(); the host arrays are the
  // rank's local particles (owned and halo copies) between pull_host() and push_host().
  void set_hooks(StepHooks* hooks) { hooks_ = hooks; }
  ParticleSet& local_particles();
  void pull_host();
  // resized: particles were added or removed (scratch arrays follow).
  void push_host(bool resized);
  // The next step's dt (the ranks agree on the first one).
  void set_dt(double dt) { dt_ = dt; }

  double time() const { return time_; }
  long step_count() const { return step_; }
  double dt() const { return dt_; }
  // Largest fluid speed at the end of the last step (infinite if any is not finite).
  double last_max_speed() const { return last_speed_; }
  // Particles not inactive, as of the last sort by bucket (CPU) or step (CUDA).
  long active_count() const;
  // Sorts by bucket, with their neighbour-structure rebuilds, since construction.
  long rebuild_count() const;
  const StageConstants& constants() const { return k_; }
  const BucketGrid& grid() const { return *grid_; }
  const PhysicsParams& params() const { return params_; }
  const std::array<double, kNumStages>& stage_seconds() const;
  void reset_stage_seconds();
  std::string backend_name() const;
  // Changes threads, schedule and engine between steps (benchmarks compare variants).
  void set_options(const SolverOptions& options);
  // The backend, for its own tests and benchmarks and the decomposition's halo.
  StepBackend& backend() { return *backend_; }

 private:
  template <class Fn>
  void timed(Stage s, Fn&& fn);
  // timed(), and with hooks one segment of the step between the hooks' host waits
  // (StepBackend::run_segment; without hooks the whole step replays).
  template <class Fn>
  void queued(Stage s, Fn&& fn);
  void hook(StepHooks::Point point);
  // A stage the peers read, `stage(StagePart)`, and its halo refresh at `point`.
  template <class Fn>
  void stage_then_halo(Stage s, StepHooks::Point point, Fn&& stage);
  void run_stages();
  void move_solids();
  double next_dt(real max_speed) const;

  PhysicsParams params_;
  StageConstants k_;
  std::unique_ptr<BucketGrid> grid_;
  std::unique_ptr<StepBackend> backend_;
  double time_ = 0;
  long step_ = 0;
  double dt_ = 0;
  double last_speed_ = 0;
  StepHooks* hooks_ = nullptr;
  int segment_ = 0;  // the next segment of the step's stages (queued)
};

// The solver for a backend; throws std::runtime_error where it is not available
// (no CUDA build, no GPU, not enough GPU memory, an engine the backend lacks).
std::unique_ptr<Solver> make_solver(Backend backend, const Case& c, const SolverOptions& options);
std::unique_ptr<Solver> make_solver(Backend backend, const PhysicsParams& params,
                                    ParticleSet particles, const SolverOptions& options,
                                    const SolverStart& start);

}  // namespace mps

// The explicit MPS solver. This class is the CPU (OpenMP) reference path; the CUDA
// backend derives from it and overrides the stages (HOOMD style).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mps/bucket_grid.hpp"
#include "mps/case.hpp"
#include "mps/pair_terms.hpp"
#include "mps/particles.hpp"

namespace mps {

enum class Schedule { kStatic, kDynamic, kGuided };

class Solver;

// Points inside a step where a domain decomposition exchanges data (src/mpi). A hook
// reads and writes the particle arrays on the host: pull_host() first, push_host() after.
struct StepHooks {
  enum Point {
    kStepBegin,       // before the sort: migrate particles, rebuild the halo copies
    kAfterPredict,    // halo positions and velocities before collision / density
    kAfterCollision,  // halo positions and velocities before density (textbook)
    kAfterDensity,    // halo pressures (and number densities) before the gradient
  };
  virtual ~StepHooks() = default;
  virtual void at(Point point, Solver& solver) = 0;
  // Global reductions (dt and diagnostics); one rank: the value itself.
  virtual double global_max(double local) { return local; }
};
enum class Backend { kCpu, kCuda };

struct SolverOptions {
  int threads = 0;  // 0: all OpenMP threads
  Schedule schedule = Schedule::kDynamic;
  int chunk = 1;
  int block_size = 0;       // CUDA: 0 = the backend's default engine
  std::string engine;       // CUDA: "" = default; "opt1", "opt2", ...
  bool cuda_graphs = true;  // CUDA: replay the stages of a step as one graph
};

// Wall-clock seconds spent per stage since the last reset.
enum Stage { kSort, kViscosity, kCollision, kDensity, kMinPressure, kGradient, kSpeed, kNumStages };
const char* stage_name(int stage);

class Solver {
 public:
  Solver(const Case& c, const SolverOptions& options);
  virtual ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  // One explicit MPS step (the paper's Proc 1 to Proc 6), then the next dt.
  void step();
  // Number density and pressure at the current positions (initial and output states).
  void update_output_fields();
  // The current state on the host, in the solver's (bucket) order.
  virtual const ParticleSet& host_particles() { return particles_; }
  // Test and benchmark hooks. sort() re-orders the particles by bucket; neighbour_pass()
  // runs one neighbour stage alone on the current state and leaves its raw result in
  // accel (viscosity: the Laplacian term; collision: the velocity after collision;
  // gradient: -grad P / rho), number_density + pressure, or min_pressure.
  void sort() {
    request_sort();
    sort_by_bucket();
  }
  virtual void neighbour_pass(Stage stage);
  virtual const std::vector<Vec3>& host_accel() { return accel_; }
  virtual const std::vector<real>& host_min_pressure() { return min_pressure_; }

  // Domain decomposition: the hooks are called inside step(); the host arrays are the
  // rank's local particles (owned and halo copies) between pull_host() and push_host().
  void set_hooks(StepHooks* hooks) { hooks_ = hooks; }
  ParticleSet& local_particles() { return particles_; }
  virtual void pull_host() {}
  // resized: particles were added or removed (scratch arrays follow).
  virtual void push_host(bool resized);

  // Replaces the state (restart); arrays of any order.
  virtual void load_state(const ParticleSet& particles, double time, long step, double dt);

  double time() const { return time_; }
  long step_count() const { return step_; }
  double dt() const { return dt_; }
  // Largest fluid speed at the end of the last step (infinite if any is not finite).
  double last_max_speed() const { return last_speed_; }
  // Particles not inactive, as of the last sort by bucket (CPU) or step (CUDA).
  long active_count() const { return active_; }
  const StageConstants& constants() const { return k_; }
  const BucketGrid& grid() const { return grid_; }
  const PhysicsParams& params() const { return params_; }
  const std::array<double, kNumStages>& stage_seconds() const { return stage_seconds_; }
  void reset_stage_seconds() { stage_seconds_.fill(0); }
  virtual std::string backend_name() const;
  // Changes threads, schedule and engine between steps (benchmarks compare variants).
  void set_options(const SolverOptions& options);

 protected:
  // Stages, in step order. Each acts on the particle arrays in place.
  virtual void sort_by_bucket();
  // Every stage after the sort up to the new velocities and positions, with the hooks
  // between them (the CUDA backend replays them as one graph).
  virtual void run_stages();
  virtual void viscosity_and_predict();
  virtual void collision();
  virtual void density_and_pressure();
  virtual void min_pressure();
  virtual void gradient_and_correct();
  virtual real max_fluid_speed();
  // A backend that keeps its order over several steps (the GPU list engine) sorts at
  // its next sort_by_bucket() after this; the CPU sorts every time anyway.
  virtual void request_sort() {}

  // Stage timing hooks around each stage of step(): wall clock here, CUDA events on
  // the GPU (where the stages run asynchronously).
  virtual void stage_begin(Stage s);
  virtual void stage_end(Stage s);

  double next_dt(real max_speed) const;
  ParticleView view();

  PhysicsParams params_;
  SolverOptions options_;
  StageConstants k_;
  BucketGrid grid_;
  ParticleSet particles_;
  std::vector<Vec3> accel_;
  std::vector<real> min_pressure_;
  double time_ = 0;
  long step_ = 0;
  double dt_ = 0;
  double last_speed_ = 0;
  long active_ = 0;
  std::array<double, kNumStages> stage_seconds_{};
  StepHooks* hooks_ = nullptr;

 private:
  template <class Fn>
  void timed(Stage s, Fn&& fn);
  void hook(StepHooks::Point point);
  std::vector<int> sort_keys_, order_;
  double stage_t0_ = 0;
  std::unique_ptr<struct SoaPositions> soa_;  // scratch of the SIMD density pass
};

// The solver for a backend; throws std::runtime_error where it is not available
// (no CUDA build, no GPU, not enough GPU memory).
std::unique_ptr<Solver> make_solver(Backend backend, const Case& c, const SolverOptions& options);

}  // namespace mps

// The MPS step sequence, written once over the backends (step_backend.hpp).
#include "mps/solver.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>

#include "cpu/bucket_loop.hpp"
#include "motion/body_pose.hpp"
#include "neighbour/bucket_grid.hpp"
#include "physics/lattice.hpp"
#include "physics/particle_update.hpp"
#include "physics/particle_view.hpp"
#include "physics/time_step.hpp"
#include "solver/step_backend.hpp"

namespace mps {

const char* stage_name(int stage) {
  static const char* names[kNumStages] = {"sort",     "viscosity",     "collision",
                                          "density",  "wall_pressure", "min_pressure",
                                          "gradient", "shift",         "max_speed"};
  return stage >= 0 && stage < kNumStages ? names[stage] : "?";
}

Solver::Solver(const Case& c, const SolverOptions& options)
    : Solver(make_cpu_backend, c.physics, c.particles, options) {}

Solver::Solver(BackendFactory make_backend, const PhysicsParams& params, ParticleSet particles,
               const SolverOptions& options, const SolverStart& start)
    : params_(params),
      k_(make_stage_constants(params)),
      grid_(std::make_unique<BucketGrid>(params)),
      time_(start.time),
      step_(start.step),
      dt_(start.dt) {
  // No stage sums a dummy's own density (has_own_density): they start at zero, so the
  // output never shows a value carried in from elsewhere (an extrapolated pressure is
  // recomputed every step).
  for (std::size_t i = 0; i < particles.size(); ++i)
    if (particles.type[i] == kDummy && !k_.continuity) {
      particles.number_density[i] = 0;
      if (!k_.wall_extrapolation) particles.pressure[i] = 0;
    }
  if (!(dt_ > 0))
    dt_ = next_dt(
        std::max(max_fluid_speed(host_view(particles)), real(max_solid_speed(params_, time_))));
  backend_ = make_backend(StepContext{params_, k_, *grid_}, std::move(particles), options);
  if (!start.last_sort_positions.empty()) backend_->restore_last_sort(start.last_sort_positions);
}

Solver::~Solver() = default;

template <class Fn>
void Solver::timed(Stage s, Fn&& fn) {
  backend_->stage_begin(s);
  fn();
  backend_->stage_end(s);
}

template <class Fn>
void Solver::queued(Stage s, Fn&& fn) {
  if (hooks_ == nullptr) return timed(s, fn);
  backend_->run_segment(segment_++, dt_, [&] { timed(s, fn); });
}

void Solver::hook(StepHooks::Point point) {
  if (hooks_) hooks_->at(point, *this);
}

void Solver::step() {
  move_solids();
  hook(StepHooks::kStepBegin);
  timed(kSort, [&] { backend_->sort_by_bucket(); });
  hook(StepHooks::kAfterSort);
  backend_->run_stages([&] { run_stages(); }, dt_, hooks_ == nullptr);
  time_ += dt_;
  ++step_;
  real speed = 0;
  timed(kSpeed, [&] { speed = backend_->max_fluid_speed(); });
  if (hooks_) speed = real(hooks_->global_max(speed));
  last_speed_ = speed;
  // Moving walls count in the CFL limit and in the GPU list's rebuild check alike.
  const real moving = std::max(speed, real(max_solid_speed(params_, time_)));
  dt_ = next_dt(moving);  // Proc 6
  backend_->plan_next_step(dt_, moving);
}

std::string Solver::host_steps_reason() const {
  if (hooks_ != nullptr)
    return "decomposed: the halo exchanges between stages; the launches between two "
           "exchanges replay as CUDA graphs unless --no-graphs";
  if (!params_.motions.empty()) return "moving solids: their poses come from the host";
  return backend_->host_steps_reason();
}

bool Solver::steps_on_gpu() const {
  return host_steps_reason().empty();
}

long Solver::advance(double until, long max_steps, double fault_speed) {
  if (steps_on_gpu()) {
    StepRun run;
    run.time = time_;
    run.dt = dt_;
    run.until = until;
    run.budget = max_steps;
    run.fault_speed = fault_speed;
    run.limits = time_step_limits(params_);
    const StepsRun done = backend_->run_steps(run, [&] { run_stages(); });
    time_ = done.time;
    step_ += done.steps;
    if (done.steps > 0) {
      dt_ = done.dt;
      last_speed_ = done.speed;
    }
    return done.steps;
  }
  long done = 0;
  while (done < max_steps && time_ < until) {
    step();
    ++done;
    if (!(std::isfinite(last_speed_) && last_speed_ <= fault_speed)) break;
  }
  return done;
}

// The walls of moving solids go to their pose at the end of the step before the sort,
// so that the buckets, the decomposition's migration and every stage see them there.
void Solver::move_solids() {
  if (params_.motions.empty()) return;
  backend_->move_solids(rigid_steps(params_.motions, time_, time_ + dt_));
}

// With overlapping hooks the sent slots' part goes first and their values travel while
// the rest computes; the stage's timer spans both parts.
template <class Fn>
void Solver::stage_then_halo(Stage s, StepHooks::Point point, Fn&& stage) {
  if (hooks_ == nullptr || !hooks_->overlaps()) {
    queued(s, [&] { stage(StagePart::kAll); });
    hook(point);
    return;
  }
  queued(s, [&] {
    stage(StagePart::kSent);
    hooks_->send(point, *this);
    stage(StagePart::kRest);
  });
  hooks_->receive(point, *this);
}

// Proc 2 to Proc 5, with the decomposition's exchanges between them.
void Solver::run_stages() {
  segment_ = 0;
  stage_then_halo(kViscosity, StepHooks::kAfterPredict,
                  [&](StagePart part) { backend_->viscosity_and_predict(dt_, part); });
  if (params_.collision)
    stage_then_halo(kCollision, StepHooks::kAfterCollision,
                    [&](StagePart part) { backend_->collision(dt_, part); });
  stage_then_halo(kDensity, StepHooks::kAfterDensity,
                  [&](StagePart part) { backend_->density_and_pressure(dt_, part); });
  // The walls read the fluid's pressures, the peers' halo fluid's too (refreshed above);
  // the peers' gradients then read these walls' (refreshed after).
  if (params_.wall_pressure == WallPressure::kExtrapolated)
    stage_then_halo(kWallPressure, StepHooks::kAfterWallPressure,
                    [&](StagePart part) { backend_->wall_pressure(part); });
  if (params_.gradient_form == GradientForm::kMinimum)
    queued(kMinPressure, [&] { backend_->min_pressure(); });
  // The corrector's refresh, due at the next step's begin, overlaps the gradient's rest
  // where nothing moves the particles before then (shifting, moving solids).
  const auto gradient = [&](StagePart part) { backend_->gradient_and_correct(dt_, part); };
  if (params_.shifting == Shifting::kNone && params_.motions.empty())
    stage_then_halo(kGradient, StepHooks::kAfterCorrect, gradient);
  else
    queued(kGradient, [&] { gradient(StagePart::kAll); });
  if (params_.shifting != Shifting::kNone) queued(kShift, [&] { backend_->shift(); });
}

void Solver::update_output_fields() {
  backend_->sort_by_bucket();
  backend_->density_and_pressure(0, StagePart::kAll);
  if (params_.wall_pressure == WallPressure::kExtrapolated)
    backend_->wall_pressure(StagePart::kAll);
  if (params_.output_pressure == OutputPressure::kSmoothed) backend_->smooth_output_pressure();
}

double Solver::next_dt(real max_speed) const {
  return mps::next_dt(time_step_limits(params_), max_speed);
}

const ParticleSet& Solver::host_particles() {
  return backend_->host_particles();
}
std::shared_ptr<ParticleCopy> Solver::copy_particles() {
  return backend_->copy_particles();
}

namespace {
class ReadyCopy final : public ParticleCopy {
 public:
  explicit ReadyCopy(ParticleSet p) : p_(std::make_shared<const ParticleSet>(std::move(p))) {}
  std::shared_ptr<const ParticleSet> get() override { return p_; }

 private:
  std::shared_ptr<const ParticleSet> p_;
};
}  // namespace

std::shared_ptr<ParticleCopy> ready_copy(ParticleSet particles) {
  return std::make_shared<ReadyCopy>(std::move(particles));
}
void Solver::sort() {
  backend_->request_rebuild();
  backend_->sort_by_bucket();
}
void Solver::neighbour_pass(Stage stage) {
  backend_->neighbour_pass(stage);
}
const std::vector<Vec3>& Solver::host_accel() {
  return backend_->host_accel();
}
const std::vector<real>& Solver::host_min_pressure() {
  return backend_->host_min_pressure();
}
void Solver::request_rebuild() {
  backend_->request_rebuild();
}
std::vector<Vec3> Solver::last_sort_positions() const {
  return backend_->last_sort_positions();
}
ParticleSet& Solver::local_particles() {
  return backend_->local_particles();
}
void Solver::pull_host() {
  backend_->pull_host();
}
void Solver::push_host(bool resized) {
  backend_->push_host(resized);
}
long Solver::active_count() const {
  return backend_->active_count();
}
long Solver::rebuild_count() const {
  return backend_->rebuild_count();
}
const std::array<double, kNumStages>& Solver::stage_seconds() const {
  return backend_->stage_seconds();
}
void Solver::reset_stage_seconds() {
  backend_->reset_stage_seconds();
}
std::string Solver::backend_name() const {
  return backend_->name();
}
void Solver::set_options(const SolverOptions& options) {
  backend_->set_options(options);
}

}  // namespace mps

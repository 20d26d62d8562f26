#include "mps/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "cpu/bucket_loop.hpp"
#include "cpu/number_density_simd.hpp"
#include "mps/lattice.hpp"
#include "mps/particle_update.hpp"

namespace mps {
namespace {

// Calls fn with the scheme's weight type, so the pair terms are compiled per scheme.
template <class Fn>
void with_weights(Scheme scheme, Fn&& fn) {
  if (scheme == Scheme::kPFlow)
    fn(PFlowWeights{});
  else
    fn(TextbookWeights{});
}

#ifdef _OPENMP
omp_sched_t omp_kind(Schedule s) {
  switch (s) {
    case Schedule::kStatic:
      return omp_sched_static;
    case Schedule::kGuided:
      return omp_sched_guided;
    case Schedule::kDynamic:
      break;
  }
  return omp_sched_dynamic;
}
#endif

}  // namespace

const char* stage_name(int stage) {
  static const char* names[kNumStages] = {"sort",         "viscosity", "collision", "density",
                                          "min_pressure", "gradient",  "max_speed"};
  return stage >= 0 && stage < kNumStages ? names[stage] : "?";
}

Solver::Solver(const Case& c, const SolverOptions& options)
    : params_(c.physics),
      options_(options),
      k_(make_stage_constants(c.physics)),
      grid_(c.physics),
      particles_(c.particles),
      soa_(std::make_unique<SoaPositions>()) {
  set_options(options);
  accel_.assign(particles_.size(), Vec3{});
  min_pressure_.assign(particles_.size(), real(0));
  dt_ = next_dt(max_fluid_speed());
}

Solver::~Solver() = default;

void Solver::set_options(const SolverOptions& options) {
  options_ = options;
#ifdef _OPENMP
  if (options_.threads > 0) omp_set_num_threads(options_.threads);
  omp_set_schedule(omp_kind(options_.schedule), std::max(1, options_.chunk));
#endif
}

std::string Solver::backend_name() const {
  std::ostringstream s;
  s << "cpu (";
#ifdef _OPENMP
  static const char* names[] = {"static", "dynamic", "guided"};
  s << omp_get_max_threads() << " OpenMP threads, schedule " << names[int(options_.schedule)] << ","
    << std::max(1, options_.chunk);
#else
  s << "1 thread, no OpenMP";
#endif
  s << ")";
  return s.str();
}

ParticleView Solver::view() {
  ParticleView v;
  v.pos = particles_.position.data();
  v.vel = particles_.velocity.data();
  v.accel = accel_.data();
  v.pressure = particles_.pressure.data();
  v.number_density = particles_.number_density.data();
  v.min_pressure = min_pressure_.data();
  v.type = particles_.type.data();
  v.n = static_cast<int>(particles_.size());
  return v;
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void Solver::stage_begin(Stage) {
  stage_t0_ = wall_seconds();
}

void Solver::stage_end(Stage s) {
  stage_seconds_[s] += wall_seconds() - stage_t0_;
}

template <class Fn>
void Solver::timed(Stage s, Fn&& fn) {
  stage_begin(s);
  fn();
  stage_end(s);
}

void Solver::hook(StepHooks::Point point) {
  if (hooks_) hooks_->at(point, *this);
}

void Solver::step() {
  hook(StepHooks::kStepBegin);
  timed(kSort, [&] { sort_by_bucket(); });
  run_stages();
  time_ += dt_;
  ++step_;
  real speed = 0;
  timed(kSpeed, [&] { speed = max_fluid_speed(); });
  if (hooks_) speed = real(hooks_->global_max(speed));
  last_speed_ = speed;
  dt_ = next_dt(speed);  // Proc 6
}

void Solver::run_stages() {
  timed(kViscosity, [&] { viscosity_and_predict(); });
  hook(StepHooks::kAfterPredict);
  const bool textbook = params_.scheme == Scheme::kTextbook;
  if (textbook) {
    timed(kCollision, [&] { collision(); });
    hook(StepHooks::kAfterCollision);
  }
  timed(kDensity, [&] { density_and_pressure(); });
  hook(StepHooks::kAfterDensity);
  if (textbook) timed(kMinPressure, [&] { min_pressure(); });
  timed(kGradient, [&] { gradient_and_correct(); });
}

void Solver::push_host(bool resized) {
  if (!resized) return;
  accel_.assign(particles_.size(), Vec3{});
  min_pressure_.assign(particles_.size(), real(0));
}

void Solver::update_output_fields() {
  sort_by_bucket();
  density_and_pressure();
}

void Solver::load_state(const ParticleSet& particles, double time, long step, double dt) {
  particles_ = particles;
  accel_.assign(particles_.size(), Vec3{});
  min_pressure_.assign(particles_.size(), real(0));
  time_ = time;
  step_ = step;
  dt_ = dt;
}

double Solver::next_dt(real max_speed) const {
  if (params_.dt_fixed > 0) return params_.dt_fixed;
  double dt = std::min(params_.dt_max, params_.acoustic * params_.l0 / params_.sound_speed);
  if (max_speed > 0) dt = std::min(dt, params_.cfl * params_.l0 / double(max_speed));
  return dt;
}

// Counting sort by bucket: each bucket's particles become contiguous, in their previous
// relative order (stable), inactive particles last.
void Solver::sort_by_bucket() {
  const int n = static_cast<int>(particles_.size());
  const GridGeometry& g = grid_.geometry();
  const int nb = grid_.num_buckets();
  sort_keys_.resize(n);
  for_each_particle(n, [&](int i) {
    int b = is_active(particles_.type[i]) ? bucket_of(particles_.position[i], g) : -1;
    if (b < 0) particles_.type[i] = kInactive;
    sort_keys_[i] = b < 0 ? nb : b;
  });
  std::vector<Bucket>& buckets = grid_.buckets();
  std::vector<int> start(nb + 1, 0);
  for (int key : sort_keys_) ++start[key];
  int sum = 0;
  for (int b = 0; b <= nb; ++b) {
    const int c = start[b];
    if (b < nb) {
      buckets[b].first = sum;
      buckets[b].count = c;
    }
    start[b] = sum;
    sum += c;
  }
  active_ = sum - (n - start[nb]);
  order_.resize(n);
  for (int i = 0; i < n; ++i) order_[start[sort_keys_[i]]++] = i;
  particles_.reorder(order_);
}

void Solver::neighbour_pass(Stage stage) {
  const ParticleView p = view();
  const BucketView g = grid_.view();
  if (stage == kDensity && options_.engine != "opt1")
    return number_density_simd(params_.scheme, p, k_, g, *soa_);
  with_weights(params_.scheme, [&](auto w) {
    using W = decltype(w);
    switch (stage) {
      case kViscosity:
        return run_bucket_loop(ViscosityTerm<W>{p, k_}, g);
      case kCollision:
        return run_bucket_loop(CollisionTerm{p, k_}, g);
      case kDensity:
        return run_bucket_loop(NumberDensityTerm<W>{p, k_}, g);
      case kMinPressure:
        return run_bucket_loop(MinPressureTerm{p, k_}, g);
      case kGradient:
        if (params_.scheme == Scheme::kPFlow) return run_bucket_loop(PFlowGradientTerm{p, k_}, g);
        return run_bucket_loop(TextbookGradientTerm{p, k_}, g);
      default:
        throw std::invalid_argument("neighbour_pass: not a neighbour stage");
    }
  });
}

void Solver::viscosity_and_predict() {
  neighbour_pass(kViscosity);
  const ParticleView p = view();
  const real dt = real(dt_);
  for_each_particle(p.n, [&](int i) { predict(p, i, k_.gravity, dt); });
}

void Solver::collision() {
  neighbour_pass(kCollision);
  const ParticleView p = view();
  const real dt = real(dt_);
  for_each_particle(p.n, [&](int i) { apply_collision(p, i, dt); });
}

void Solver::density_and_pressure() {
  neighbour_pass(kDensity);
}

void Solver::min_pressure() {
  neighbour_pass(kMinPressure);
}

void Solver::gradient_and_correct() {
  neighbour_pass(kGradient);
  const ParticleView p = view();
  const real dt = real(dt_);
  const GridGeometry& g = grid_.geometry();
  for_each_particle(p.n, [&](int i) { correct(p, i, dt, g); });
}

real Solver::max_fluid_speed() {
  const ParticleView p = view();
  real max2 = 0;
#pragma omp parallel for reduction(max : max2) schedule(static)
  for (int i = 0; i < p.n; ++i) max2 = std::max(max2, fluid_speed2(p, i));
  // fluid_speed2 maps non-finite states to +inf, which the reduction keeps
  return std::sqrt(max2);
}

}  // namespace mps

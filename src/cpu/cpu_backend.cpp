// The CPU backend: OpenMP over target buckets ("1 thread / 1 bucket"), the reference
// path every other backend is tested against.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "cpu/bucket_loop.hpp"
#include "cpu/momentum_simd.hpp"
#include "cpu/number_density_simd.hpp"
#include "neighbour/bucket_grid.hpp"
#include "physics/continuity_density.hpp"
#include "physics/particle_update.hpp"
#include "physics/smoothed_pressure.hpp"
#include "physics/wall_pressure.hpp"
#include "solver/engine_table.hpp"
#include "solver/step_backend.hpp"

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

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class CpuBackend final : public StepBackend {
 public:
  CpuBackend(const StepContext& context, ParticleSet particles, const SolverOptions& options)
      : params_(context.params),
        k_(context.k),
        grid_(context.grid),
        particles_(std::move(particles)) {
    set_options(options);
    resize_scratch();
  }

  std::string name() const override {
    std::ostringstream s;
    s << "cpu (";
#ifdef _OPENMP
    static const char* names[] = {"static", "dynamic", "guided"};
    s << omp_get_max_threads() << " OpenMP threads, schedule " << names[int(options_.schedule)]
      << "," << std::max(1, options_.chunk);
#else
    s << "1 thread, no OpenMP";
#endif
    s << "; engine " << engine_->name << ")";
    return s.str();
  }

  void set_options(const SolverOptions& options) override {
    engine_ = &find_engine(Backend::kCpu, options.engine);
    options_ = options;
    rebuild_ = true;  // an engine that sorts when due starts from a sort
#ifdef _OPENMP
    if (options_.threads > 0) omp_set_num_threads(options_.threads);
    omp_set_schedule(omp_kind(options_.schedule), std::max(1, options_.chunk));
#endif
  }

  void sort_by_bucket() override;
  void request_rebuild() override {
    rebuild_ = true;
  }
  void plan_next_step(double dt, real max_speed) override;

  void move_solids(const RigidSteps& steps) override {
    moving_ = steps;
    const ParticleView p = view();
    for_each_particle(p.n, [&](int i) { move_with_body(p, i, steps); });
  }
  // The CPU computes a split stage whole in its first part (StagePart): its ranks'
  // threads have nothing to overlap the messages with.
  void viscosity_and_predict(double dt, StagePart part) override {
    if (part == StagePart::kRest) return;
    neighbour_pass(kViscosity);
    const ParticleView p = view();
    for_each_particle(p.n, [&](int i) { predict(p, i, k_.gravity, real(dt)); });
  }
  void collision(double dt, StagePart part) override {
    if (part == StagePart::kRest) return;
    neighbour_pass(kCollision);
    const ParticleView p = view();
    for_each_particle(p.n, [&](int i) { apply_collision(p, i, real(dt)); });
  }
  void density_and_pressure(double dt, StagePart part) override {
    if (part == StagePart::kRest) return;
    density_dt_ = dt;
    neighbour_pass(kDensity);
    density_dt_ = 0;  // a pass alone (Solver::neighbour_pass) advances nothing, as CUDA's
    if (k_.continuity) {
      const ParticleView p = view();
      for_each_particle(p.n, [&](int i) { advance_compression(p, i, real(dt), k_); });
    }
  }
  void wall_pressure(StagePart part) override {
    if (part == StagePart::kRest) return;
    const ParticleView p = view();
    const BucketView g = grid_.view();
    with_weights(params_.scheme, [&](auto w) {
      run_bucket_loop(WallPressureTerm<decltype(w)>{{p, k_}, moving_.count ? &moving_ : nullptr},
                      g);
    });
  }
  void smooth_output_pressure() override {
    const ParticleView p = view();
    const BucketView g = grid_.view();
    with_weights(params_.scheme, [&](auto w) {
      run_bucket_loop(SmoothedPressureTerm<decltype(w)>{p, k_}, g);
    });
    for_each_particle(p.n, [&](int i) {
      if (is_fluid(p.type[i])) p.pressure[i] = p.min_pressure[i];
    });
  }
  // The SIMD gradient finds the minimum form's least pressure itself, from its own staged
  // rows (momentum_simd.cpp), so the step has no pass for it.
  void min_pressure() override {
    if (!simd_gradient()) neighbour_pass(kMinPressure);
  }
  bool simd_gradient() const {
    return engine_->engine == Engine::kSimd &&
           params_.gradient_correction == GradientCorrection::kNone;
  }
  void gradient_and_correct(double dt, StagePart part) override {
    if (part == StagePart::kRest) return;
    neighbour_pass(kGradient);
    const ParticleView p = view();
    const GridGeometry& g = grid_.geometry();
    for_each_particle(p.n, [&](int i) { correct(p, i, real(dt), g); });
  }
  void shift() override {
    neighbour_pass(kShift);
    const ParticleView p = view();
    const GridGeometry& g = grid_.geometry();
    for_each_particle(p.n, [&](int i) { apply_shift(p, i, g); });
  }
  real max_fluid_speed() override {
    return mps::max_fluid_speed(view());
  }
  long active_count() const override {
    return active_;
  }
  long rebuild_count() const override {
    return sorts_;
  }

  void stage_begin(Stage) override {
    stage_t0_ = wall_seconds();
  }
  void stage_end(Stage s) override {
    stage_seconds_[s] += wall_seconds() - stage_t0_;
  }
  const std::array<double, kNumStages>& stage_seconds() override {
    return stage_seconds_;
  }
  void reset_stage_seconds() override {
    stage_seconds_.fill(0);
  }

  void neighbour_pass(Stage stage) override;
  const std::vector<Vec3>& host_accel() override {
    return accel_;
  }
  const std::vector<real>& host_min_pressure() override {
    return min_pressure_;
  }

  const ParticleSet& host_particles() override {
    return particles_;
  }
  ParticleSet& local_particles() override {
    return particles_;
  }
  void pull_host() override {}
  void push_host(bool resized) override {
    if (resized) resize_scratch();
    rebuild_ = true;  // a hook changed the state: its order and buckets are not known
    restored_sort_ = false;
  }
  std::vector<Vec3> last_sort_positions() const override {
    const bool kept = engine_->sorts_when_due && !rebuild_ && !restored_sort_;
    return kept ? sorted_position_ : std::vector<Vec3>{};
  }
  void restore_last_sort(std::vector<Vec3> positions) override {
    if (!engine_->sorts_when_due || positions.size() != particles_.size()) return;
    sorted_position_ = std::move(positions);
    restored_sort_ = true;
  }

  // The halo is rebuilt with the sort: every step, or when due (sorts_when_due).
  bool rebuild_due() const override {
    return rebuild_ || !engine_->sorts_when_due;
  }
  const std::vector<std::int64_t>& local_ids() override {
    return particles_.id;
  }
  void set_halo_slots(const HaloSlots& slots) override {
    slots_ = slots;
  }
  // The host arrays serve either memory: there is no other.
  void pack_halo_values(HaloFields fields, HaloMemory) override {
    pack_halo_slots(fields, view(), slots_.sent_for(fields), sent_values_);
    received_values_.resize(slots_.received_for(fields).size() * halo_width(fields));
  }
  HaloBuffers packed_halo_values() override {
    return {sent_values_.data(), received_values_.data()};
  }
  void unpack_halo_values(HaloFields fields, HaloMemory) override {
    unpack_halo_slots(fields, view(), slots_.received_for(fields), received_values_);
  }

 private:
  void resize_scratch() {
    accel_.assign(particles_.size(), Vec3{});
    min_pressure_.assign(particles_.size(), real(0));
  }
  ParticleView view() {
    ParticleView v = host_view(particles_);
    v.accel = accel_.data();
    v.min_pressure = min_pressure_.data();
    return v;
  }

  const PhysicsParams& params_;
  const StageConstants& k_;
  BucketGrid& grid_;
  SolverOptions options_;
  const EngineEntry* engine_ = nullptr;
  ParticleSet particles_;
  std::vector<Vec3> accel_;
  std::vector<real> min_pressure_;
  std::vector<int> sort_keys_, order_;
  HaloSlots slots_;  // a decomposed run's halo
  std::vector<real> sent_values_, received_values_;
  CandidateSoa soa_;           // scratch of the SIMD density pass
  CandidateSoa momentum_soa_;  // and of its viscosity, collision and gradient passes
  double density_dt_ = 0;      // the continuity model's step, in density_and_pressure's pass
  RigidSteps moving_;          // the moving solids' last step (the wall pressure's a_w)
  long active_ = 0, sorts_ = 0;
  // The rebuild check of an engine that sorts when due: the positions at the last sort,
  // and whether the next sort is due.
  std::vector<Vec3> sorted_position_;  // sorts_when_due: at the last sort (NaN: inactive)
  bool restored_sort_ = false;         // the next sort keys by sorted_position_ (a restart)
  bool rebuild_ = true;
  double stage_t0_ = 0;
  std::array<double, kNumStages> stage_seconds_{};
};

// Counting sort by bucket: each bucket's particles become contiguous, in their previous
// relative order (stable), inactive particles last. Every step, or only when the
// rebuild check asks (sorts_when_due): the passes then read the last sort's buckets.
void CpuBackend::sort_by_bucket() {
  if (!rebuild_due()) return;
  const int n = static_cast<int>(particles_.size());
  const GridGeometry& g = grid_.geometry();
  const int nb = grid_.num_buckets();
  // A restart keys by the positions of the run's last sort: the particles are still in
  // its order, so the sort keeps them there and rebuilds its buckets.
  const bool restored = std::exchange(restored_sort_, false);
  // By bucket and x slice (sort_key_of), as the GPU sorts: the same order on both.
  const int keys = nb * kSlicesPerBucket;  // the inactive particles' key
  sort_keys_.resize(n);
  for_each_particle(n, [&](int i) {
    const Vec3 r = restored ? sorted_position_[i] : particles_.position[i];
    const bool sorted_active = restored ? !std::isnan(r.x) : is_active(particles_.type[i]);
    const int key = sorted_active ? sort_key_of(r, g) : -1;
    if (key < 0) particles_.type[i] = kInactive;
    sort_keys_[i] = key < 0 ? keys : key;
  });
  std::vector<Bucket>& buckets = grid_.buckets();
  std::vector<int> start(keys + 1, 0);
  for (int key : sort_keys_) ++start[key];
  int sum = 0;
  for (int key = 0; key <= keys; ++key) {
    const int c = start[key];
    if (key < keys) {
      Bucket& b = buckets[key / kSlicesPerBucket];
      if (key % kSlicesPerBucket == 0) {
        b.first = sum;
        b.count = 0;
      }
      b.count += c;
    }
    start[key] = sum;
    sum += c;
  }
  active_ = sum - (n - start[keys]);
  order_.resize(n);
  for (int i = 0; i < n; ++i) order_[start[sort_keys_[i]]++] = i;
  particles_.reorder(order_);
  if (engine_->sorts_when_due && !restored) {
    sorted_position_ = particles_.position;
    const real unsorted = std::numeric_limits<real>::quiet_NaN();
    for (int i = int(active_); i < n; ++i) sorted_position_[i] = {unsorted, unsorted, unsorted};
  }
  rebuild_ = false;
  ++sorts_;
}

// The GPU list engine's rule (cuda/neighbour_search.cu) over the buckets' skin
// (BucketGrid::skin): two particles approach by at most twice the largest
// displacement since the sort, and the next step moves each by about dt * speed
// (doubled for the step's acceleration); sort before a pair within the radius could lie
// in buckets that are not neighbours.
void CpuBackend::plan_next_step(double dt, real max_speed) {
  if (!engine_->sorts_when_due || rebuild_) return;
  if (sorted_position_.size() != particles_.size()) {  // changed without push_host
    rebuild_ = true;
    return;
  }
  const ParticleView p = view();
  real most2 = 0;
#pragma omp parallel for reduction(max : most2) schedule(static)
  for (int i = 0; i < p.n; ++i)
    if (is_active(p.type[i])) most2 = std::max(most2, norm2(p.pos[i] - sorted_position_[i]));
  const double reach = std::sqrt(double(most2)) + 2 * dt * double(max_speed);
  if (!(2 * reach < grid_.skin())) rebuild_ = true;  // a non-finite state sorts too
}

void CpuBackend::neighbour_pass(Stage stage) {
  const ParticleView p = view();
  const BucketView g = grid_.view();
  if (engine_->engine == Engine::kSimd) {
    switch (stage) {
      case kDensity:
        // The continuity model's pass is not vectorised: it runs on the scalar loop.
        if (!k_.continuity) return number_density_simd(params_.scheme, p, k_, g, soa_);
        break;
      case kViscosity:
        return viscosity_simd(params_.scheme, p, k_, g, momentum_soa_);
      case kCollision:
        return collision_simd(p, k_, g, grid_.geometry(), real(grid_.skin()), momentum_soa_);
      case kMinPressure:
        return min_pressure_simd(p, k_, g, momentum_soa_);
      case kGradient:
        // The matrix-corrected gradient is not vectorised: it runs on the scalar loop.
        if (simd_gradient())
          return pressure_gradient_simd(params_.scheme, params_.gradient_form, p, k_, g,
                                        momentum_soa_);
        break;
      default:
        break;  // the others as opt1
    }
  }
  with_weights(params_.scheme, [&](auto w) {
    using W = decltype(w);
    switch (stage) {
      case kViscosity:
        return run_bucket_loop(ViscosityTerm<W>{p, k_}, g);
      case kCollision:
        return run_bucket_loop(CollisionTerm{p, k_}, g);
      case kDensity:
        if (k_.continuity) return run_bucket_loop(ContinuityDensityTerm<W>{p, k_, &density_dt_}, g);
        return run_bucket_loop(NumberDensityTerm<W>{p, k_}, g);
      case kMinPressure:
        return run_bucket_loop(MinPressureTerm{p, k_}, g);
      case kGradient:
        return with_gradient_term(params_.scheme, params_.gradient_form,
                                  params_.gradient_correction, p, k_,
                                  [&](auto term) { run_bucket_loop(term, g); });
      case kShift:
        return run_bucket_loop(ParticleShiftTerm<W>{p, k_}, g);
      default:
        throw std::invalid_argument("neighbour_pass: not a neighbour stage");
    }
  });
}

}  // namespace

std::unique_ptr<StepBackend> make_cpu_backend(const StepContext& context, ParticleSet particles,
                                              const SolverOptions& options) {
  return std::make_unique<CpuBackend>(context, std::move(particles), options);
}

}  // namespace mps

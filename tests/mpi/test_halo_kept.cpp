// The halo kept between rebuilds (parallel.halo = "slots"), on the CPU. The GPU list
// engine keeps its halo for several steps (until its rebuild check is due) and refreshes
// only the halo's values in between; the CPU sorts every step, so its halo is rebuilt
// every step and that path would go untested in CI. Here the CPU backend is wrapped so
// that its rebuild check is due only every kKeep-th step, with a bucket skin wide enough
// for it: a bucket is re (1 + 1.0) wide, and a particle moves at most 0.1 l0 a step
// (CFL 0.1), so in kKeep = 8 steps two particles close at most 1.6 l0 of the re = 2.1 l0
// skin, and the halo built at the first of them still holds every neighbour. The CPU
// still re-orders every step, so the slots are found again after each sort. A halo that
// went stale, or slots that did not follow the sort, would put neighbours l0 out of
// place at once; the ranks must stay within rounding of one rank, as RankEquivalence
// asks of the rebuilt halo.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "mpi_support.hpp"
#include "physics/pair_terms.hpp"
#include "solver/engine_table.hpp"
#include "solver/step_backend.hpp"

namespace mps::test {
namespace {

constexpr long kKeep = 8;

// The CPU backend with its rebuild check due every kKeep-th time it is asked.
class KeptHaloBackend final : public StepBackend {
 public:
  explicit KeptHaloBackend(std::unique_ptr<StepBackend> cpu) : b_(std::move(cpu)) {}
  bool rebuild_due() const override { return asked_++ % kKeep == 0; }
  // Says it splits, so that the hooks take the overlapped refreshes, the corrector's
  // (StepHooks::kAfterCorrect, instead of the next step's begin) too; the CPU computes
  // each stage whole in kSent, as StagePart allows.
  bool splits_stages() const override { return true; }

  std::string name() const override { return b_->name(); }
  void set_options(const SolverOptions& o) override { b_->set_options(o); }
  void sort_by_bucket() override { b_->sort_by_bucket(); }
  void request_rebuild() override { b_->request_rebuild(); }
  void move_solids(const RigidSteps& s) override { b_->move_solids(s); }
  void viscosity_and_predict(double dt, StagePart s) override { b_->viscosity_and_predict(dt, s); }
  void collision(double dt, StagePart s) override { b_->collision(dt, s); }
  void density_and_pressure(double dt, StagePart s) override { b_->density_and_pressure(dt, s); }
  void wall_pressure(StagePart s) override { b_->wall_pressure(s); }
  void min_pressure() override { b_->min_pressure(); }
  void gradient_and_correct(double dt, StagePart s) override { b_->gradient_and_correct(dt, s); }
  void shift() override { b_->shift(); }
  void smooth_output_pressure() override { b_->smooth_output_pressure(); }
  real max_fluid_speed() override { return b_->max_fluid_speed(); }
  void plan_next_step(double dt, real v) override { b_->plan_next_step(dt, v); }
  long active_count() const override { return b_->active_count(); }
  long rebuild_count() const override { return b_->rebuild_count(); }
  void run_stages(const std::function<void()>& f, double dt, bool r) override {
    b_->run_stages(f, dt, r);
  }
  void stage_begin(Stage s) override { b_->stage_begin(s); }
  void stage_end(Stage s) override { b_->stage_end(s); }
  const std::array<double, kNumStages>& stage_seconds() override { return b_->stage_seconds(); }
  void reset_stage_seconds() override { b_->reset_stage_seconds(); }
  void neighbour_pass(Stage s) override { b_->neighbour_pass(s); }
  const std::vector<Vec3>& host_accel() override { return b_->host_accel(); }
  const std::vector<real>& host_min_pressure() override { return b_->host_min_pressure(); }
  const ParticleSet& host_particles() override { return b_->host_particles(); }
  ParticleSet& local_particles() override { return b_->local_particles(); }
  void pull_host() override { b_->pull_host(); }
  void push_host(bool resized) override { b_->push_host(resized); }
  const std::vector<std::int64_t>& local_ids() override { return b_->local_ids(); }
  void set_halo_slots(const HaloSlots& s) override { b_->set_halo_slots(s); }
  void pack_halo_values(HaloFields f, HaloMemory m) override { b_->pack_halo_values(f, m); }
  HaloBuffers packed_halo_values() override { return b_->packed_halo_values(); }
  void unpack_halo_values(HaloFields f, HaloMemory m) override { b_->unpack_halo_values(f, m); }
  std::shared_ptr<ParticleCopy> copy_particles() override { return b_->copy_particles(); }
  PeerRecords take_for_peers(ExchangeKind k, const ExchangeBoxes& b) override {
    return b_->take_for_peers(k, b);
  }
  void add_records(ExchangeKind k, const std::vector<unsigned char>& r) override {
    b_->add_records(k, r);
  }
  void remove_ids(const std::vector<std::int64_t>& ids) override { b_->remove_ids(ids); }

 private:
  std::unique_ptr<StepBackend> b_;
  mutable long asked_ = 0;
};

std::unique_ptr<StepBackend> make_kept_halo_backend(const StepContext& context,
                                                    ParticleSet particles,
                                                    const SolverOptions& options) {
  return std::make_unique<KeptHaloBackend>(
      make_cpu_backend(context, std::move(particles), options));
}

// dambreak_2d shrunk as in BisectionEquivalence (every cut through the water), wide buckets.
Case kept_halo_case(std::vector<std::string> sets = {}, const std::string& skin = "1.0") {
  for (const char* s : {"tank.interior=[0.25,0.2]", "fluid.size=[0.1,0.15]"}) sets.emplace_back(s);
  sets.emplace_back("time.bucket_skin=" + skin);
  return load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml", sets);
}

// The bound: 13 times the rounding spread of 4 ranks (7.5e-6 l0 in 400 steps; 0 at 2 and
// 3). Left stale, the corrector's refresh (the viscosity then reads the halo's motion of
// the step before) puts the 2 ranks 2.8e-4 l0 off.
void expect_kept_halo_matches_one_rank(const Case& c, double tolerance_l0 = 1e-4,
                                       BackendFactory backend = make_kept_halo_backend,
                                       SolverOptions options = one_thread()) {
  constexpr long kSteps = 400;
  const ParticleSet want = world_rank() == 0 ? run_single(c, kSteps) : ParticleSet{};
  const Decomposition d = decompose(DecompositionKind::kBisection, c, world_size());
  const BucketGrid grid(c.physics);
  Solver s(backend, c.physics, slab_particles(c.particles, d, grid.geometry(), world_rank()),
           options);
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, s);
  for (long k = 0; k < kSteps; ++k) s.step();
  const long sorts = s.rebuild_count();
  const ParticleSet got = gather_particles(MPI_COMM_WORLD, ex->owned(s));
  if (world_rank() != 0) return;
  expect_ids_complete(got, c.particles.size());
  const Difference diff = compare(got, want);
  EXPECT_EQ(diff.type_mismatches, 0);
  EXPECT_LE(diff.max_position, tolerance_l0 * c.physics.l0);
  // the wrapped CPU engine still sorts every step; simd-kept only when due
  if (!find_engine(Backend::kCpu, options.engine).sorts_when_due) {
    EXPECT_GE(sorts, kSteps);
  }
  std::printf("%d ranks, %s, %ld sorts in %ld steps: largest difference %.3g l0\n", world_size(),
              options.engine.empty() ? "halo rebuilt every 8th step" : options.engine.c_str(),
              sorts, kSteps, diff.max_position / c.physics.l0);
}

TEST(KeptHalo, RanksMatchOneRankWithTheHaloRebuiltEveryEighthStep) {
  expect_kept_halo_matches_one_rank(kept_halo_case());
}

// The continuity density model's compression is state the halo must carry, and its
// diffusion must see a fluid particle's copy (typed wall) as fluid. Either fault moves
// particles by 4e-3 l0 (a copy taken as wall) or 6e-4 l0 (a compression not refreshed,
// stale for up to 8 steps) in 400 steps here, so the bound is 1e-4 l0: still 13 times
// the rounding spread of 4 ranks (7.5e-6 l0).
TEST(KeptHalo, ContinuityDensityRanksMatchOneRank) {
  expect_kept_halo_matches_one_rank(
      kept_halo_case({"physics.density_model=\"continuity\"", "physics.pressure_gradient=\"sum\""}),
      1e-4);
}

// The extrapolated wall pressure (the P1 case's walls) over several ranks: a wall particle
// beside a cut reads the peer's fluid (refreshed after the density) and the peer's
// gradient reads its pressure (refreshed after the walls', StepHooks::kAfterWallPressure).
TEST(KeptHalo, ExtrapolatedWallPressureRanksMatchOneRank) {
  expect_kept_halo_matches_one_rank(
      kept_halo_case({"physics.density_model=\"continuity\"", "physics.pressure_gradient=\"sum\"",
                      "physics.wall_pressure=\"extrapolated\""}),
      1e-4);
}

// The engine that keeps its order until its own rebuild check is due (simd-kept): the
// halo kept and rebuilt with it, on that engine's bucket skin (0.2: a rebuild every few
// steps here).
TEST(KeptHalo, SimdKeptEngineRanksMatchOneRank) {
  SolverOptions o = one_thread();
  o.engine = "simd-kept";
  expect_kept_halo_matches_one_rank(kept_halo_case({}, "0.2"), 1e-3, make_cpu_backend, o);
}

}  // namespace
}  // namespace mps::test

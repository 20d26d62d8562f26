// The CPU engine that sorts by bucket only when its rebuild check asks (simd-kept)
// against the one that sorts every step (simd): the same pairs summed in another
// order, so the two runs may part only as far as rounding does. The scale of that is
// measured in the same test: simd on buckets of another size (its order changes, its
// pairs do not). A missed pair would put a particle out of place by far more.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mps/solver.hpp"
#include "solver/engine_table.hpp"
#include "solver/step_backend.hpp"

namespace mps {
namespace {

// 0.07 s of dambreak_2d: the column has started to collapse.
constexpr long kSteps = 1000;

struct RunEnd {
  std::vector<Vec3> position;  // by particle id
  long sorts = 0;
};

RunEnd run(const std::string& engine, double skin) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                           {"time.bucket_skin=" + std::to_string(skin)});
  SolverOptions o;
  o.engine = engine;
  Solver s(c, o);
  for (long k = 0; k < kSteps; ++k) s.step();
  RunEnd r;
  r.sorts = s.rebuild_count();
  const ParticleSet& p = s.host_particles();
  r.position.resize(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) r.position[std::size_t(p.id[k])] = p.position[k];
  return r;
}

double largest_difference(const RunEnd& a, const RunEnd& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.position.size(); ++i)
    d = std::max(d, double(norm2(a.position[i] - b.position[i])));
  return std::sqrt(d);
}

TEST(KeptOrder, SortingWhenDueMatchesSortingEveryStepToRounding) {
  const double l0 = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml").physics.l0;
  const RunEnd every = run("simd", 0.2), kept = run("simd-kept", 0.2), other = run("simd", 0.1);
  const double spread = largest_difference(every, other), apart = largest_difference(every, kept);
  std::printf("  simd-kept: %ld sorts in %ld steps; apart %.3g l0, rounding spread %.3g l0\n",
              kept.sorts, kSteps, apart / l0, spread / l0);
  EXPECT_LT(kept.sorts, kSteps / 2) << "the check should keep the order over several steps";
  EXPECT_GE(every.sorts, kSteps);
  // 10 times the spread of a pure re-ordering, and at least 1e-4 l0
  EXPECT_LE(apart, std::max(10 * spread, 1e-4 * l0));
}

// The passes on the buckets kept since the last sort against the same passes of a copy
// of the state that sorts first, particle by particle, every 97th step until `until`.
// The pairs are the same, so only rounding may part them; a pair missing from the kept
// buckets would change its particle's sum by a whole term.
void expect_kept_buckets_hold_every_pair(const Case& c, double until,
                                         std::initializer_list<Stage> stages) {
  SolverOptions o;
  o.engine = "simd-kept";
  const PhysicsParams physics = physics_for(Backend::kCpu, o, c.physics, long(c.particles.size()));
  Solver s(make_cpu_backend, physics, c.particles, o);
  const auto by_id = [](const ParticleSet& p, const std::vector<Vec3>& a) {
    std::vector<Vec3> out(p.size(), Vec3{});
    for (std::size_t k = 0; k < p.size(); ++k)
      if (p.type[k] == kFluid) out[std::size_t(p.id[k])] = a[k];
    return out;
  };
  int checks = 0;
  double worst = 0;
  while (s.time() < until) {
    s.step();
    if (s.step_count() % 97 != 0) continue;
    const ParticleSet state = s.host_particles();
    Solver sorted(make_cpu_backend, physics, state, o);
    sorted.sort();
    for (const Stage stage : stages) {
      s.neighbour_pass(stage);
      sorted.neighbour_pass(stage);
      const std::vector<Vec3> kept = by_id(s.host_particles(), s.host_accel());
      const std::vector<Vec3> fresh = by_id(sorted.host_particles(), sorted.host_accel());
      double scale = 0, apart = 0;
      for (std::size_t i = 0; i < fresh.size(); ++i) {
        scale = std::max(scale, double(norm2(fresh[i])));
        apart = std::max(apart, double(norm2(kept[i] - fresh[i])));
      }
      worst = std::max(worst, std::sqrt(apart / scale));
      ++checks;
    }
  }
  std::printf("  %d checks, %ld sorts in %ld steps: largest difference %.3g of the largest sum\n",
              checks, s.rebuild_count(), s.step_count(), worst);
  EXPECT_LT(s.rebuild_count(), s.step_count() / 2);
  EXPECT_LE(worst, 1e-4);  // float rounding of sums over about 20 neighbours: ~1e-6
}

// Into the violent phase of the same case (to 0.2 s).
TEST(KeptOrder, KeptBucketsHoldEveryPairIntoTheViolentPhase) {
  expect_kept_buckets_hold_every_pair(
      load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml"), 0.2,
      {kViscosity, kGradient});
}

// Beside a moving wall (the piston of cases/wavemaker2d.toml, through its 1 s ramp): the
// viscosity pass, which walks the same pairs as every other pass. (Its gradient, matrix-
// corrected beside extrapolated wall pressures, is not compared: a copy of the state
// does not give it the same inputs; simd, sorting every step, parts from its copy by as
// much, 0.76 of the largest sum, 2026-12-22.)
TEST(KeptOrder, KeptBucketsHoldEveryPairBesideAMovingPiston) {
  const std::string l0 = "0.02";
  expect_kept_buckets_hold_every_pair(
      load_case(std::string(MPS_SOURCE_DIR) + "/cases/wavemaker2d.toml",
                {"tank.interior=[2.5,0.4]", "fluid.size=[2.49,0.19]", "domain.max=[2.6,0.8]",
                 "particles.spacing=" + l0}),
      1.5, {kViscosity});
}

}  // namespace
}  // namespace mps

// A decomposed run matches the single-rank run: same particles, same active count,
// positions within float tolerance (the sums run in another order across a boundary,
// and the flow amplifies the rounding differences).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "mpi_support.hpp"
#include "physics/pair_terms.hpp"

namespace mps::test {
namespace {

struct Scenario {
  const char* file;
  long steps;
  double tolerance_l0;  // largest position difference allowed, in units of l0
  DecompositionKind kind = DecompositionKind::kSlabs;
  std::vector<std::string> sets = {};  // --set overrides of the case
};

void expect_equivalent(const Scenario& sc) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + sc.file, sc.sets);
  const ParticleSet want = world_rank() == 0 ? run_single(c, sc.steps) : ParticleSet{};
  const Decomposition d = decompose(sc.kind, c, world_size());
  const ParticleSet got = run_decomposed(c, d, sc.steps, 50);
  if (world_rank() != 0) return;
  expect_ids_complete(got, c.particles.size());
  const Difference diff = compare(got, want);
  EXPECT_EQ(diff.type_mismatches, 0);
  EXPECT_EQ(got.size() - got.count(kInactive), want.size() - want.count(kInactive));
  EXPECT_LE(diff.max_position, sc.tolerance_l0 * c.physics.l0);
  std::printf("%s, %d ranks (%s), %ld steps: largest position difference %.3g l0\n", sc.file,
              world_size(), to_string(sc.kind), sc.steps, diff.max_position / c.physics.l0);
}

TEST(RankEquivalence, DambreakSmall) {
  expect_equivalent({"dambreak_small.toml", 200, 1e-3});
}

// 3D boxes: cut along x and z, with edge peers at 4 ranks.
TEST(RankEquivalence, DambreakSmallBisection) {
  expect_equivalent({"dambreak_small.toml", 200, 1e-3, DecompositionKind::kBisection});
}

// 400 steps (t = 0.03 s, the collapse under way): with the default collision, rounding
// differences grow faster than without it, and at 1000 steps 4 ranks were 2.8e-2 l0 from
// 1 rank on an H200 machine (2026-12-16). The violent phase is covered against the
// measured rounding spread by BisectionEquivalence.*.
TEST(RankEquivalence, Dambreak2d) {
  expect_equivalent({"dambreak_2d.toml", 400, 1e-2});
}

// The tank moves (sloshing2d: x = 5 mm sin(2 pi 1.15 t)): its wall and dummy particles
// migrate between slabs as they move, and every rank moves its halo copies alike.
TEST(RankEquivalence, Sloshing2dMovingTank) {
  expect_equivalent({"sloshing2d.toml", 800, 1e-2});
}

TEST(RankEquivalence, Sloshing2dMovingTankBisection) {
  expect_equivalent({"sloshing2d.toml", 800, 1e-2, DecompositionKind::kBisection});
}

// The extrapolated wall pressure on the shaken tank: a wall beside a cut reads the peer's
// fluid, the peer's gradient reads that wall's pressure (StepHooks::kAfterWallPressure),
// and the walls' acceleration enters both ranks' extrapolation alike. Slabs: 5e-5 l0,
// where leaving out the second refresh puts particles 1.4e-4 l0 off in 800 steps and
// rounding alone left 0 at 2, 3 and 4 ranks (this VM, 2026-12-22); bisection (3e-5 l0
// of rounding at 3 ranks, 2.5e-4 without the refresh) within the moving tank's 1e-2.
TEST(RankEquivalence, Sloshing2dExtrapolatedWallPressure) {
  const std::vector<std::string> extrapolated{"physics.wall_pressure=\"extrapolated\""};
  expect_equivalent({"sloshing2d.toml", 800, 5e-5, DecompositionKind::kSlabs, extrapolated});
  expect_equivalent({"sloshing2d.toml", 800, 1e-2, DecompositionKind::kBisection, extrapolated});
}

}  // namespace
}  // namespace mps::test

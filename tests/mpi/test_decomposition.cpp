// Slabs, halo, migration and re-balancing on small hand-built particle sets.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <set>
#include <stdexcept>

#include "mpi_support.hpp"
#include "physics/pair_terms.hpp"

namespace mps::test {
namespace {

constexpr int kColumns = 8;

// A 2D grid of kColumns x 2 buckets with two particles in each column, ids 2c and
// 2c + 1 (fluid and wall), at rest.
Case line_case() {
  Case c;
  c.physics.dim = 2;
  c.physics.gravity = {0, 0, 0};
  const double side = BucketGrid(c.physics).side();
  c.physics.domain_max = {kColumns * side, 2 * side, 0};
  for (int col = 0; col < kColumns; ++col) {
    const real x = real((col + 0.5) * side);
    c.particles.add({x, real(0.3 * side), 0}, {}, kFluid);
    c.particles.add({x, real(0.7 * side), 0}, {}, kWall);
  }
  return c;
}

int column_of_id(std::int64_t id) {
  return int(id / 2);
}

std::set<std::int64_t> ids_in_columns(int lo, int hi) {
  std::set<std::int64_t> ids;
  for (int col = std::max(0, lo); col < std::min(kColumns, hi); ++col) {
    ids.insert(2 * col);
    ids.insert(2 * col + 1);
  }
  return ids;
}

std::set<std::int64_t> ids_of(const ParticleSet& p) {
  return {p.id.begin(), p.id.end()};
}

// A rank's solver and exchange over the equal-width slabs of line_case().
struct Rank {
  Case c = line_case();
  Decomposition d{kColumns, world_size()};
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  int lo = d.first_column(world_rank()), hi = d.end_column(world_rank());
};

TEST(Decomposition, EqualWidthAndOwner) {
  const Decomposition d(8, 3);
  EXPECT_EQ(d.cuts(), (std::vector<int>{0, 2, 5, 8}));
  const int owners[8] = {0, 0, 1, 1, 1, 2, 2, 2};
  for (int col = 0; col < 8; ++col) EXPECT_EQ(d.owner(col), owners[col]) << "column " << col;
  EXPECT_THROW(Decomposition(2, 3), std::invalid_argument);
  EXPECT_THROW(Decomposition(std::vector<int>{0, 3, 3, 8}), std::invalid_argument);
}

TEST(Decomposition, BalancedByCountWithAColumnEach) {
  EXPECT_EQ(Decomposition::balanced(std::vector<long>(8, 1), 4).cuts(),
            (std::vector<int>{0, 2, 4, 6, 8}));
  EXPECT_EQ(Decomposition::balanced({10, 10, 0, 0, 0, 0, 10, 10}, 2).cuts(),
            (std::vector<int>{0, 2, 8}));
  // all particles in one column: the other slabs still get one column each
  EXPECT_EQ(Decomposition::balanced({100, 0, 0, 0, 0, 0, 0, 1}, 4).cuts(),
            (std::vector<int>{0, 1, 2, 3, 8}));
}

TEST(HaloExchange, HoldsOwnSlabAndOneColumnEachSide) {
  Rank r;
  r.ex->at(StepHooks::kStepBegin, *r.s);
  EXPECT_EQ(ids_of(r.s->local_particles()), ids_in_columns(r.lo - 1, r.hi + 1));
  EXPECT_EQ(ids_of(r.ex->owned(*r.s)), ids_in_columns(r.lo, r.hi));
  const ParticleSet& p = r.s->local_particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const int col = column_of_id(p.id[i]);
    const bool halo = col < r.lo || col >= r.hi;
    // fluid copies are frozen as walls; owned particles keep their type
    EXPECT_EQ(p.type[i], p.id[i] % 2 == 0 && !halo ? kFluid : kWall) << "id " << p.id[i];
  }
  // a second rebuild replaces the halo instead of adding to it
  r.ex->at(StepHooks::kStepBegin, *r.s);
  EXPECT_EQ(r.s->local_particles().size(), ids_in_columns(r.lo - 1, r.hi + 1).size());
}

TEST(HaloExchange, MigratesParticlesThatCrossABoundary) {
  Rank r;
  const double side = r.s->grid().side();
  // each rank pushes its fluid particle of the last column right, of the first left
  ParticleSet& p = r.s->local_particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    const int col = column_of_id(p.id[i]);
    if (col == r.hi - 1 && r.hi < kColumns) p.position[i].x += real(side);
    if (col == r.lo && r.lo > 0) p.position[i].x -= real(side);
  }
  r.ex->at(StepHooks::kStepBegin, *r.s);
  std::set<std::int64_t> want;
  for (int col = 0; col < kColumns; ++col) {
    const int id = 2 * col;
    int moved = col;
    if (col == r.d.end_column(r.d.owner(col)) - 1 && col + 1 < kColumns) ++moved;
    if (col == r.d.first_column(r.d.owner(col)) && col > 0) --moved;
    if (r.d.owner(moved) == world_rank()) want.insert(id);
    if (r.d.owner(col) == world_rank()) want.insert(id + 1);
  }
  EXPECT_EQ(ids_of(r.ex->owned(*r.s)), want);
  const ParticleSet all = gather_particles(MPI_COMM_WORLD, r.ex->owned(*r.s));
  if (world_rank() == 0) expect_ids_complete(all, r.c.particles.size());
}

TEST(HaloExchange, RefreshFindsTheCopiesAfterTheSort) {
  Rank r;
  r.ex->at(StepHooks::kStepBegin, *r.s);
  r.s->sort();  // reorders the local arrays, as step() does next
  ParticleSet& p = r.s->local_particles();
  const std::set<std::int64_t> owned = ids_in_columns(r.lo, r.hi);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!owned.count(p.id[i])) continue;
    p.velocity[i] = {real(p.id[i]), 0, 0};
    p.pressure[i] = real(10 * p.id[i]);
  }
  r.ex->at(StepHooks::kAfterPredict, *r.s);
  r.ex->at(StepHooks::kAfterDensity, *r.s);
  // Within a step only the fluid moves: the walls' copies keep their motion from the
  // step's begin, and every copy takes the pressures.
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool moved = owned.count(p.id[i]) || p.id[i] % 2 == 0;  // even ids: fluid
    EXPECT_EQ(p.velocity[i].x, moved ? real(p.id[i]) : real(0)) << "id " << p.id[i];
    EXPECT_EQ(p.pressure[i], real(10 * p.id[i])) << "id " << p.id[i];
  }
}

TEST(HaloExchange, RebalanceFollowsTheParticles) {
  Case c = line_case();
  const double side = BucketGrid(c.physics).side();
  for (int k = 0; k < 40; ++k) c.particles.add({real(1.5 * side), real(0.5 * side), 0}, {}, kWall);
  const Decomposition d(kColumns, world_size());
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  ex->at(StepHooks::kStepBegin, *s);  // the halo must not count
  EXPECT_EQ(column_counts(c.particles, s->grid().geometry())[1], 3 + 1 + 40);  // fluid 3, walls 1
  const std::vector<long> work = ex->rebalance(*s);
  EXPECT_EQ(std::accumulate(work.begin(), work.end(), 0L), 4 * kColumns + 40);
  const Decomposition want = balanced_decomposition(c, world_size());
  ASSERT_EQ(ex->decomposition().cuts(), want.cuts());
  const ParticleSet mine = ex->owned(*s);
  for (std::size_t i = 0; i < mine.size(); ++i)
    EXPECT_EQ(want.owner(column_of(mine.position[i], s->grid().geometry())), world_rank());
  const ParticleSet all = gather_particles(MPI_COMM_WORLD, mine);
  if (world_rank() == 0) expect_ids_complete(all, c.particles.size());
}

// dambreak_2d, narrowed: with equal-width slabs only rank 0 starts with fluid.
TEST(HaloExchange, RanksWithoutFluidStepAlong) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                           {"tank.interior=[0.3,0.15]", "fluid.size=[0.045,0.095]"});
  const int columns = BucketGrid(c.physics).geometry().nx;
  const Decomposition d(columns, world_size());
  constexpr long kSteps = 100;
  const ParticleSet want = world_rank() == 0 ? run_single(c, kSteps) : ParticleSet{};
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  if (world_rank() > 0) {
    EXPECT_EQ(s->local_particles().count(kFluid), 0u);
  }
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  for (long k = 0; k < kSteps; ++k) s->step();
  const ParticleSet got = gather_particles(MPI_COMM_WORLD, ex->owned(*s));
  if (world_rank() != 0) return;
  expect_ids_complete(got, c.particles.size());
  const Difference diff = compare(got, want);
  EXPECT_EQ(diff.type_mismatches, 0);
  EXPECT_LT(diff.max_position, 1e-4 * c.physics.l0);
}

}  // namespace
}  // namespace mps::test

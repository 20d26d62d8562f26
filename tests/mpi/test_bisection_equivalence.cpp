// A bisection run on 2, 3 or 4 ranks against one rank, both schemes, through a dam
// break's violent phase, particle by particle (by id), re-balanced every 100 steps.
//
// The tolerance. Splitting the particles over ranks changes nothing but the order of
// the neighbour sums (halo copies and migrated particles sit elsewhere in a bucket's
// list; a bucket lies in one box, so nothing changes before particles migrate), so the
// ranks must stay as close to one rank as another summation order on one rank does.
// That rounding-only spread is measured here at every comparison: the same case on one
// rank with its particles given in reverse and in shuffled order (the counting sort by
// bucket keeps the given order inside a bucket, so every sum runs in another order);
// these one-rank runs are spread over the ranks. It grows with the flow's chaos: the
// largest difference is 3e-4 to 4e-4 l0 at step 500, 0.4 to 1.2 l0 at step 1500, and 7
// to 33 l0 at steps 2500 and 3000, once the front has hit the far wall and splashes
// (single particles of the spray go different ways; RMS 1 to 2 l0). Measured at 2 to 4
// ranks the rank difference stayed between 0 and 1.4 times that spread, the largest and
// the RMS alike; the test allows 4 times the larger of the two orders' spreads (largest
// and RMS) at every 500 steps, and no more particles of another type (left the domain)
// than 4 times theirs plus 2. The early comparisons carry the weight: with the halo's
// corner copies left out (tried once by hand) the 4 ranks were off by 0.24 l0 at step
// 500, a thousand times the spread, and failed there, while by step 2500 the chaos hides
// such an error.
//
// On one GPU shared by the ranks the same comparison runs on the CUDA backend (its
// references too), whose list engine keeps its order between sorts: the halo is then
// rebuilt only when a sort is due and refreshed slot by slot in between.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

#include "mpi_support.hpp"
#include "mps/cuda_backend.hpp"
#include "physics/pair_terms.hpp"
#include "solver/step_backend.hpp"

namespace mps::test {
namespace {

constexpr long kSteps = 3000, kCompareEvery = 500, kRebalanceEvery = 100;
constexpr double kFactor = 4;

// dambreak_2d shrunk: a 0.1 x 0.15 m column in a 0.25 x 0.2 m tank (600 fluid and about
// 750 wall and dummy particles), so that the water dominates the work and every cut of
// the bisection passes through it at 2, 3 and 4 ranks. 3000 steps (0.2 s): the front
// hits the far wall at about 0.1 s, runs up it and falls back.
Case shrunk_dambreak(const char* scheme) {
  return load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                   {"tank.interior=[0.25,0.2]", "fluid.size=[0.1,0.15]",
                    std::string("case.scheme=\"") + scheme + "\""});
}

struct Spread {
  double max = 0, rms = 0;  // [m]
  long types = 0;
};

Spread spread(const ParticleSet& got, const ParticleSet& want) {
  Spread s;
  double sum = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    const double d = std::sqrt(double(norm2(got.position[i] - want.position[i])));
    s.max = std::max(s.max, d);
    sum += d * d;
    s.types += got.type[i] != want.type[i];
  }
  s.rms = std::sqrt(sum / double(want.size()));
  return s;
}

std::unique_ptr<Solver> one_rank_in_order(const Case& c, const std::vector<std::size_t>& order,
                                          Backend backend) {
  Case r = c;
  r.particles.reorder(order);
  return make_solver(backend, r, one_thread());
}

void expect_equivalent(const char* scheme, Backend backend = Backend::kCpu,
                       HaloPath path = HaloPath::kSlots) {
  const Case c = shrunk_dambreak(scheme);
  const double l0 = c.physics.l0;
  const Decomposition d = decompose(DecompositionKind::kBisection, c, world_size());
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), backend, one_thread());
  EXPECT_GT(s->local_particles().count(kFluid), 0u)
      << "rank " << world_rank() << " owns no fluid: a cut misses the water";
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s, path);
  const GridGeometry g = s->grid().geometry();
  if (world_rank() == 0)
    std::printf("%s, %d ranks: %s\n", scheme, world_size(),
                d.describe(d.rank_work(bucket_work(c.particles, g), g)).c_str());

  // The ranks also step the one-rank reference and the two other orders, one solver each
  // on ranks 0, 1, 2 in turn, and gather them to rank 0 for the comparisons.
  std::vector<std::size_t> order(c.particles.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::vector<std::vector<std::size_t>> orders{order, {order.rbegin(), order.rend()}, order};
  std::shuffle(orders[2].begin(), orders[2].end(), std::mt19937(15));
  std::vector<std::unique_ptr<Solver>> refs(orders.size());
  for (std::size_t k = 0; k < orders.size(); ++k)
    if (int(k) % world_size() == world_rank()) refs[k] = one_rank_in_order(c, orders[k], backend);
  auto gathered = [&](std::size_t k) {
    return gather_particles(MPI_COMM_WORLD, refs[k] ? refs[k]->host_particles() : ParticleSet{});
  };
  for (long k = 1; k <= kSteps; ++k) {
    if (k > 1 && (k - 1) % kRebalanceEvery == 0) ex->rebalance(*s);
    s->step();
    for (auto& r : refs)
      if (r) r->step();
    if (k % kCompareEvery != 0) continue;
    const ParticleSet got = gather_particles(MPI_COMM_WORLD, ex->owned(*s));
    const ParticleSet want = gathered(0), reversed = gathered(1), shuffled = gathered(2);
    const long active = refs[0] ? refs[0]->active_count() : 0;
    if (world_rank() != 0) continue;
    expect_ids_complete(got, c.particles.size());
    const Spread ranks = spread(got, want);
    const Spread a = spread(reversed, want), b = spread(shuffled, want);
    const Spread rounding{std::max(a.max, b.max), std::max(a.rms, b.rms),
                          std::max(a.types, b.types)};
    std::printf(
        "  step %4ld: ranks %.3g l0 (rms %.3g), other orders %.3g l0 (rms %.3g), "
        "types %ld / %ld\n",
        k, ranks.max / l0, ranks.rms / l0, rounding.max / l0, rounding.rms / l0, ranks.types,
        rounding.types);
    SCOPED_TRACE("step " + std::to_string(k));
    EXPECT_LE(ranks.max, kFactor * std::max(rounding.max, 1e-6 * l0));
    EXPECT_LE(ranks.rms, kFactor * std::max(rounding.rms, 1e-7 * l0));
    EXPECT_LE(ranks.types, long(kFactor) * rounding.types + 2);
    EXPECT_EQ(got.size() - got.count(kInactive), std::size_t(active));
  }
  const std::vector<long> work = ex->work_per_rank(*s);  // collective
  const long sorts = s->rebuild_count(), split = s->backend().split_parts();
  const long replayed = s->backend().replayed_segments();
  if (world_rank() == 0)
    std::printf(
        "  after: %s; rank 0 sorted %ld times in %ld steps, split %ld stages, replayed %ld "
        "segments\n",
        ex->decomposition().describe(work).c_str(), sorts, kSteps, split, replayed);
  // The GPU's default path sends each stage's sent slots before the rest computes, and
  // replays the launches between the hooks as graphs where the halo was not rebuilt.
  if (backend == Backend::kCuda && path == HaloPath::kSlots) {
    EXPECT_GT(split, 0);
  }
  if (backend == Backend::kCuda && path != HaloPath::kState) {
    EXPECT_GT(replayed, kSteps);
  }
}

bool have_gpu() {
  return cuda_device_count() > 0;
}

TEST(BisectionEquivalence, PFlowThroughTheViolentPhase) {
  expect_equivalent("pflow");
}

TEST(BisectionEquivalence, TextbookThroughTheViolentPhase) {
  expect_equivalent("textbook");
}

TEST(BisectionEquivalence, PFlowOnOneSharedGpu) {
  if (!have_gpu()) GTEST_SKIP() << "no CUDA GPU";
  expect_equivalent("pflow", Backend::kCuda);
}

TEST(BisectionEquivalence, TextbookOnOneSharedGpu) {
  if (!have_gpu()) GTEST_SKIP() << "no CUDA GPU";
  expect_equivalent("textbook", Backend::kCuda);
}

// The halo's values sent once each stage is whole (the path before the split stages).
TEST(BisectionEquivalence, PFlowOnOneSharedGpuAfterWholeStages) {
  if (!have_gpu()) GTEST_SKIP() << "no CUDA GPU";
  expect_equivalent("pflow", Backend::kCuda, HaloPath::kSlotsAfterStages);
}

// The earliest path (the whole state through the host, the halo rebuilt every step).
TEST(BisectionEquivalence, PFlowOnOneSharedGpuThroughTheHost) {
  if (!have_gpu()) GTEST_SKIP() << "no CUDA GPU";
  expect_equivalent("pflow", Backend::kCuda, HaloPath::kState);
}

}  // namespace
}  // namespace mps::test

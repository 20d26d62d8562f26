// The recursive coordinate bisection: boxes that tile the grid, symmetric peers, work
// balance; and the exchange over its boxes (halo from edge and corner peers, migration
// to any peer, re-balancing that moves boxes) on a hand-built particle grid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <stdexcept>

#include "mpi_support.hpp"
#include "physics/pair_terms.hpp"

namespace mps::test {
namespace {

GridGeometry grid_of(int nx, int ny, int nz) {
  GridGeometry g;
  g.nx = nx, g.ny = ny, g.nz = nz;
  return g;
}

// A lumpy work: some empty buckets, some heavy ones.
std::vector<long> lumpy_work(const GridGeometry& g) {
  std::vector<long> work(g.num_buckets());
  for (int b = 0; b < g.num_buckets(); ++b) work[b] = (b * 7919L) % 13 < 4 ? 0 : (b * 104729L) % 50;
  return work;
}

void expect_tiles(const Decomposition& d, const GridGeometry& g) {
  for (int r = 0; r < d.ranks(); ++r)
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(d.box(r).lo[a], 0);
      EXPECT_LE(d.box(r).hi[a], (std::array<int, 3>{g.nx, g.ny, g.nz})[a]);
      EXPECT_GE(d.box(r).hi[a] - d.box(r).lo[a], 1) << "rank " << r << " axis " << a;
    }
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        int holders = 0, holder = -1;
        for (int r = 0; r < d.ranks(); ++r)
          if (d.box(r).contains({x, y, z})) ++holders, holder = r;
        ASSERT_EQ(holders, 1) << "bucket " << x << " " << y << " " << z;
        ASSERT_EQ(d.owner({x, y, z}), holder);
      }
}

TEST(Bisection, BoxesTileTheGridForAnyRankCount) {
  for (const GridGeometry& g : {grid_of(13, 7, 9), grid_of(17, 11, 1), grid_of(3, 2, 2)}) {
    for (int ranks = 1; ranks <= std::min(16, g.num_buckets()); ++ranks) {
      SCOPED_TRACE(std::to_string(g.nx) + "x" + std::to_string(g.ny) + "x" + std::to_string(g.nz) +
                   " buckets, " + std::to_string(ranks) + " ranks");
      const Decomposition d = Decomposition::bisection(lumpy_work(g), g, ranks);
      EXPECT_EQ(d.kind(), DecompositionKind::kBisection);
      ASSERT_EQ(d.ranks(), ranks);
      expect_tiles(d, g);
    }
  }
  const GridGeometry g = grid_of(3, 2, 2);
  EXPECT_THROW(Decomposition::bisection(lumpy_work(g), g, 13), std::invalid_argument);
}

TEST(Bisection, PeersAreSymmetricAndTouch) {
  const GridGeometry g = grid_of(13, 7, 9);
  for (int ranks : {2, 3, 8, 16}) {
    const Decomposition d = Decomposition::bisection(lumpy_work(g), g, ranks);
    std::size_t most = 0;
    for (int r = 0; r < ranks; ++r) {
      const std::vector<int> peers = d.peers(r);
      most = std::max(most, peers.size());
      EXPECT_TRUE(std::is_sorted(peers.begin(), peers.end()));
      for (int q = 0; q < ranks; ++q) {
        const bool peer = std::count(peers.begin(), peers.end(), q) > 0;
        const std::vector<int> back = d.peers(q);
        EXPECT_EQ(peer, std::count(back.begin(), back.end(), r) > 0) << r << " and " << q;
        if (q == r) {
          EXPECT_FALSE(peer);
          continue;
        }
        // a peer's box holds a bucket within one bucket of this box, and only a peer's
        bool near = false;
        const BucketBox& b = d.box(q);
        for (int z = b.lo[2]; z < b.hi[2]; ++z)
          for (int y = b.lo[1]; y < b.hi[1]; ++y)
            for (int x = b.lo[0]; x < b.hi[0]; ++x) near = near || d.box(r).near({x, y, z});
        EXPECT_EQ(peer, near) << r << " and " << q;
      }
    }
    EXPECT_LE(most, 26u);
  }
}

// The best-balanced axis's cut puts the work below it within half a slice (plus one for
// rounding the target) of its share, the nearer of the two faces of the slice the share
// ends in; the axis chosen for its smaller halo may miss by the slack more, a fraction
// of the box's work, at most the whole work's. An error e of a box passes to its parts no
// larger than e, so a rank's work lies within depth x (S/2 + 1 + slack x total) of the
// mean, S the largest work of one bucket slice of the grid along any axis. The shipped
// dam breaks keep well inside that; the tighter 1.15 guards the values in
// docs/scaling.md (1.02 to 1.04 at 4 to 16 ranks).
TEST(Bisection, WorkBalancedWithinHalfASlicePerLevel) {
  for (const char* file : {"dambreak.toml", "dambreak_2d.toml"}) {
    const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + file);
    const GridGeometry g = BucketGrid(c.physics).geometry();
    const std::vector<long> work = bucket_work(c.particles, g);
    long slice = 0;
    for (int a = 0; a < 3; ++a) {
      const int n = (std::array<int, 3>{g.nx, g.ny, g.nz})[a];
      std::vector<long> s(n, 0);
      for (int b = 0; b < g.num_buckets(); ++b) {
        const int cell[3] = {b % g.nx, (b / g.nx) % g.ny, b / (g.nx * g.ny)};
        s[cell[a]] += work[b];
      }
      slice = std::max(slice, *std::max_element(s.begin(), s.end()));
    }
    const double total = double(std::accumulate(work.begin(), work.end(), 0L));
    for (int ranks = 2; ranks <= 16; ++ranks) {
      const Decomposition d = Decomposition::bisection(work, g, ranks);
      std::vector<long> mine(ranks, 0);
      for (int b = 0; b < g.num_buckets(); ++b)
        mine[d.owner({b % g.nx, (b / g.nx) % g.ny, b / (g.nx * g.ny)})] += work[b];
      const int depth = int(std::ceil(std::log2(double(ranks))));
      const double mean = total / ranks;
      for (int r = 0; r < ranks; ++r)
        EXPECT_LE(std::abs(double(mine[r]) - mean),
                  depth * (double(slice) / 2 + 1 + Decomposition::kAxisBalanceSlack * total))
            << file << ", " << ranks << " ranks, rank " << r;
      const double imbalance = double(*std::max_element(mine.begin(), mine.end())) / mean;
      if (std::string(file) == "dambreak.toml" && (ranks == 4 || ranks == 8 || ranks == 16)) {
        EXPECT_LE(imbalance, 1.15) << ranks << " ranks";
      }
    }
  }
}

// The bisection asks a level at a time; from the work per bucket and from the particles
// it places the same boxes.
TEST(Bisection, SameBoxesFromBucketWorkAndFromParticles) {
  for (const char* file : {"dambreak.toml", "dambreak_2d.toml"}) {
    const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + file);
    const GridGeometry g = BucketGrid(c.physics).geometry();
    const std::vector<long> work = bucket_work(c.particles, g);
    for (int ranks : {1, 2, 3, 5, 8, 16}) {
      const Decomposition a = Decomposition::bisection(work, g, ranks);
      const Decomposition b = Decomposition::bisection(c.particles, g, ranks);
      EXPECT_TRUE(a == b) << file << ", " << ranks << " ranks";
      for (int z = 0; z < g.nz; ++z)
        for (int y = 0; y < g.ny; ++y)
          for (int x = 0; x < g.nx; ++x) ASSERT_EQ(a.owner({x, y, z}), b.owner({x, y, z}));
    }
  }
}

// Water spread in a layer on the floor of a tall box (x 6 buckets, z 10): the longest
// axis, z, could be cut in balance only through the layer, so that every bucket of work
// lies beside the cut. Cut across x instead, as balanced, only the two columns beside
// the cut are halo.
TEST(Bisection, CutsTheAxisWithTheLeastWorkBesideTheCut) {
  const GridGeometry g = grid_of(6, 1, 10);
  std::vector<long> work(g.num_buckets(), 0);
  for (int x = 0; x < g.nx; ++x)
    for (int z = 0; z < 2; ++z) work[x + g.nx * g.ny * z] = 3;
  const Decomposition d = Decomposition::bisection(work, g, 2);
  EXPECT_EQ(d.box(0).hi[0], 3);
  EXPECT_EQ(d.box(0).hi[2], 10);
  EXPECT_EQ(d.box(1).lo[0], 3);
}

// The bisection's busiest rank receives no more halo than the slabs' on the dam break,
// at its start and with the water spread along the floor (the column stretched to three
// times its width and flattened to a third of its height: a crude stand-in for the
// surge, where cuts across the longest axis ran through the water's layer).
TEST(Bisection, BusiestHaloNoLargerThanTheSlabsOnTheDamBreak) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak.toml");
  const GridGeometry g = BucketGrid(c.physics).geometry();
  ParticleSet spread = c.particles;
  const real floor = real(c.floor_z), height = real(c.column_height);
  const real length = real(3 * c.column_width);
  for (std::size_t i = 0; i < spread.size(); ++i) {
    if (!is_fluid(spread.type[i])) continue;
    Vec3& r = spread.position[i];
    const real up = (r.z - floor) / height;  // 0 to 1 up the column
    r.x = real(c.wall_face_x) + (r.x - real(c.wall_face_x)) / real(c.column_width) * length;
    r.z = floor + up * height / 3;
  }
  for (const ParticleSet* p : {&c.particles, &spread}) {
    const std::vector<long> work = bucket_work(*p, g);
    for (int ranks : {4, 8, 16}) {
      const auto busiest = [&](DecompositionKind kind) {
        const std::vector<long> h = halo_counts(*p, Decomposition::make(kind, work, g, ranks), g);
        return *std::max_element(h.begin(), h.end());
      };
      EXPECT_LE(busiest(DecompositionKind::kBisection), busiest(DecompositionKind::kSlabs))
          << ranks << " ranks, " << (p == &spread ? "spread" : "initial");
    }
  }
}

TEST(Bisection, TwoDimensionsCutXAndYOnly) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml");
  const GridGeometry g = BucketGrid(c.physics).geometry();
  ASSERT_EQ(g.nz, 1);
  const Decomposition d = Decomposition::bisection(bucket_work(c.particles, g), g, 8);
  std::set<int> lows[2];
  for (int r = 0; r < 8; ++r) {
    EXPECT_EQ(d.box(r).lo[2], 0);
    EXPECT_EQ(d.box(r).hi[2], 1);
    for (int a = 0; a < 2; ++a) lows[a].insert(d.box(r).lo[a]);
  }
  EXPECT_GT(lows[0].size(), 1u);  // cut along x
  EXPECT_GT(lows[1].size(), 1u);  // and along y
}

// --- the exchange over bisection boxes --------------------------------------------

constexpr int kSide = 6;

// A 2D grid of kSide x kSide buckets with one fluid particle at the centre of each,
// id x + kSide y, at rest. Uniform work: 4 ranks get the four quadrants, so each has a
// face peer on each axis and a corner peer.
Case square_case() {
  Case c;
  c.physics.dim = 2;
  c.physics.gravity = {0, 0, 0};
  const double side = BucketGrid(c.physics).side();
  c.physics.domain_max = {kSide * side, kSide * side, 0};
  for (int y = 0; y < kSide; ++y)
    for (int x = 0; x < kSide; ++x)
      c.particles.add({real((x + 0.5) * side), real((y + 0.5) * side), 0}, {}, kFluid);
  return c;
}

BucketCell cell_of_id(std::int64_t id) {
  return {int(id % kSide), int(id / kSide), 0};
}

std::set<std::int64_t> ids_of(const ParticleSet& p) {
  return {p.id.begin(), p.id.end()};
}

template <class Pred>
std::set<std::int64_t> ids_where(Pred pred) {
  std::set<std::int64_t> ids;
  for (std::int64_t id = 0; id < kSide * kSide; ++id)
    if (pred(cell_of_id(id))) ids.insert(id);
  return ids;
}

struct BoxRank {
  explicit BoxRank(Case c_) : c(std::move(c_)) {}
  BoxRank() : BoxRank(square_case()) {}
  Case c;
  Decomposition d = decompose(DecompositionKind::kBisection, c, world_size());
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  const BucketBox& box() const { return ex->decomposition().box(world_rank()); }
};

TEST(BisectionExchange, HaloIsTheBoxGrownByOneBucket) {
  BoxRank r;
  ASSERT_EQ(r.s->grid().geometry().nx, kSide);
  ASSERT_EQ(r.s->grid().geometry().ny, kSide);
  if (world_size() == 4) {
    EXPECT_EQ(r.ex->peers().size(), 3u);  // two faces and a corner
  }
  r.ex->at(StepHooks::kStepBegin, *r.s);
  const BucketBox b = r.box();
  EXPECT_EQ(ids_of(r.s->local_particles()), ids_where([&](BucketCell c) { return b.near(c); }));
  EXPECT_EQ(ids_of(r.ex->owned(*r.s)), ids_where([&](BucketCell c) { return b.contains(c); }));
  const std::vector<long> halo = halo_counts(r.c.particles, r.d, r.s->grid().geometry());
  EXPECT_EQ(long(r.s->local_particles().size() - r.ex->owned(*r.s).size()), halo[world_rank()]);
  const ParticleSet& p = r.s->local_particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    EXPECT_EQ(p.type[i], b.contains(cell_of_id(p.id[i])) ? kFluid : kWall) << "id " << p.id[i];
  r.ex->at(StepHooks::kStepBegin, *r.s);  // a rebuild replaces the halo
  EXPECT_EQ(ids_of(r.s->local_particles()), ids_where([&](BucketCell c) { return b.near(c); }));
}

TEST(BisectionExchange, RefreshReachesEdgeAndCornerCopies) {
  BoxRank r;
  r.ex->at(StepHooks::kStepBegin, *r.s);
  r.s->sort();
  ParticleSet& p = r.s->local_particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!r.box().contains(cell_of_id(p.id[i]))) continue;
    p.velocity[i] = {real(p.id[i]), 0, 0};
    p.pressure[i] = real(10 * p.id[i]);
  }
  r.ex->at(StepHooks::kAfterPredict, *r.s);
  r.ex->at(StepHooks::kAfterDensity, *r.s);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.velocity[i].x, real(p.id[i])) << "id " << p.id[i];
    EXPECT_EQ(p.pressure[i], real(10 * p.id[i])) << "id " << p.id[i];
  }
}

// Every particle in a corner bucket of its box moves one bucket diagonally outwards:
// into the corner peer's box where there is one.
TEST(BisectionExchange, MigratesDiagonallyToACornerPeer) {
  BoxRank r;
  const double side = r.s->grid().side();
  const BucketBox b = r.box();
  std::vector<BucketCell> moved(kSide * kSide);
  for (std::int64_t id = 0; id < kSide * kSide; ++id) moved[id] = cell_of_id(id);
  auto step_out = [](int c, int lo, int hi) {
    if (c == lo && lo > 0) return -1;
    if (c == hi - 1 && hi < kSide) return 1;
    return 0;
  };
  ParticleSet& p = r.s->local_particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const BucketCell c = cell_of_id(p.id[i]);
    const int dx = step_out(c[0], b.lo[0], b.hi[0]), dy = step_out(c[1], b.lo[1], b.hi[1]);
    if (dx == 0 || dy == 0) continue;
    p.position[i].x += real(dx * side);
    p.position[i].y += real(dy * side);
  }
  r.ex->at(StepHooks::kStepBegin, *r.s);
  const ParticleSet mine = r.ex->owned(*r.s);
  for (std::size_t i = 0; i < mine.size(); ++i)
    EXPECT_EQ(r.d.owner(cell_of(mine.position[i], r.s->grid().geometry())), world_rank())
        << "id " << mine.id[i];
  const ParticleSet all = gather_particles(MPI_COMM_WORLD, mine);
  if (world_rank() == 0) {
    expect_ids_complete(all, r.c.particles.size());
    if (world_size() == 4) {
      // the four particles round the centre trade places across it
      for (std::int64_t id : {2 + kSide * 2, 3 + kSide * 3, 3 + kSide * 2, 2 + kSide * 3}) {
        const BucketCell c = cell_of(all.position[id], r.s->grid().geometry());
        const BucketCell was = cell_of_id(id);
        EXPECT_EQ(std::abs(c[0] - was[0]) + std::abs(c[1] - was[1]), 2) << "id " << id;
      }
    }
  }
}

// The exchange starts from boxes placed by a made-up work (all of it in one corner) and
// re-balances by the particles: the boxes change and particles travel across several
// boxes to their new owners, then the halo and refresh work over the new peers.
TEST(BisectionExchange, RebalanceMovesBoxesAndParticles) {
  const Case c = square_case();
  const GridGeometry g = BucketGrid(c.physics).geometry();
  std::vector<long> skewed(g.num_buckets(), 0);
  skewed.back() = 1;
  const Decomposition d = Decomposition::bisection(skewed, g, world_size());
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  ex->at(StepHooks::kStepBegin, *s);  // the halo must not count
  const std::vector<long> work = ex->rebalance(*s);
  EXPECT_EQ(std::accumulate(work.begin(), work.end(), 0L), 3L * kSide * kSide);
  EXPECT_EQ(work[world_rank()], 3L * long(ex->owned(*s).size()));
  const Decomposition want = decompose(DecompositionKind::kBisection, c, world_size());
  EXPECT_TRUE(ex->decomposition() == want);
  if (world_size() > 1) {
    EXPECT_FALSE(ex->decomposition() == d);
  }
  const ParticleSet mine = ex->owned(*s);
  for (std::size_t i = 0; i < mine.size(); ++i)
    EXPECT_EQ(want.owner(cell_of(mine.position[i], g)), world_rank()) << "id " << mine.id[i];
  const ParticleSet all = gather_particles(MPI_COMM_WORLD, mine);
  if (world_rank() == 0) expect_ids_complete(all, c.particles.size());
  ex->at(StepHooks::kStepBegin, *s);
  const BucketBox b = want.box(world_rank());
  EXPECT_EQ(ids_of(s->local_particles()), ids_where([&](BucketCell cell) { return b.near(cell); }));
}

}  // namespace
}  // namespace mps::test

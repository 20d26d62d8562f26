// The GPU neighbour lists: the thread builder (the default) and the tile builder list,
// for every particle, the same neighbours in the same order, and the set brute force
// finds within the list radius; on violent-phase dam-break states (2D and 3D) and on
// crowded random sets, in compact and 32-bit entries. And the GPU sort by bucket puts a
// shuffled violent-phase state in the CPU counting sort's order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bench/gpu_bench.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "physics/lattice.hpp"
#include "physics/pair_terms.hpp"
#include "solver/engine_table.hpp"
#include "support/random_particles.hpp"

namespace mps {
namespace {

// Pairs within this relative margin of the radius (squared) may be listed or not: the
// GPU decides in float, perhaps with a fused multiply-add.
constexpr double kBorder = 1e-5;

class GpuListBuild : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  }
};

// The case at the GPU default engine's skin after `steps` steps on the GPU: for
// dambreak cases, the surge against the far wall.
Case violent_case(const std::string& name, int steps) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + name);
  c.physics = physics_for(Backend::kCuda, {}, c.physics, long(c.particles.size()));
  c.physics.bucket_skin_given = true;
  auto gpu = make_solver(Backend::kCuda, c, {});
  for (int k = 0; k < steps; ++k) gpu->step();
  c.particles = gpu->host_particles();
  return c;
}

Case crowded_random_case(int dim, std::uint32_t seed) {
  testing::RandomOptions o;
  o.dim = dim;
  o.count = dim == 3 ? 4000 : 1500;
  o.crowded = o.empty_region = o.on_faces = o.at_edge = true;
  return testing::random_case(o, seed);
}

double distance2(const ParticleSet& p, std::size_t i, std::size_t j) {
  const double dx = double(p.position[j].x) - p.position[i].x;
  const double dy = double(p.position[j].y) - p.position[i].y;
  const double dz = double(p.position[j].z) - p.position[i].z;
  return dx * dx + dy * dy + dz * dz;
}

// Where each particle id sits in a set (ids are 0 .. n-1).
std::vector<std::size_t> index_by_id(const ParticleSet& p) {
  std::vector<std::size_t> where(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) where[std::size_t(p.id[i])] = i;
  return where;
}

// Brute force, by id: every listed particle's active neighbours closer than
// radius (1 - kBorder), and those within radius (1 + kBorder), ids ascending. A sweep
// over the particles in x order, so no bucket is involved. Listed: the particles some
// stage sums for (needs_neighbours; the others' lists are empty).
struct BruteLists {
  std::vector<std::vector<std::int64_t>> sure, maybe;
};

BruteLists brute_force_lists(const ParticleSet& p, double radius, const StageConstants& k) {
  const double inner = radius * radius * (1 - kBorder), outer = radius * radius * (1 + kBorder);
  std::vector<std::size_t> by_x(p.size());
  std::iota(by_x.begin(), by_x.end(), std::size_t(0));
  std::sort(by_x.begin(), by_x.end(),
            [&](std::size_t a, std::size_t b) { return p.position[a].x < p.position[b].x; });
  BruteLists b;
  b.sure.resize(p.size());
  b.maybe.resize(p.size());
  for (std::size_t s = 0; s < by_x.size(); ++s) {
    const std::size_t i = by_x[s];
    if (p.type[i] == kInactive) continue;
    for (std::size_t t = s + 1; t < by_x.size(); ++t) {
      const std::size_t j = by_x[t];
      const double dx = double(p.position[j].x) - p.position[i].x;
      if (dx * dx >= outer) break;
      if (p.type[j] == kInactive) continue;
      const double r2 = distance2(p, i, j);
      if (r2 >= outer) continue;
      for (auto* lists : {&b.maybe, r2 < inner ? &b.sure : nullptr}) {
        if (!lists) continue;
        if (needs_neighbours(p.type[i], k)) (*lists)[std::size_t(p.id[i])].push_back(p.id[j]);
        if (needs_neighbours(p.type[j], k)) (*lists)[std::size_t(p.id[j])].push_back(p.id[i]);
      }
    }
  }
  for (auto* lists : {&b.sure, &b.maybe})
    for (auto& l : *lists) std::sort(l.begin(), l.end());
  return b;
}

// The GPU lists by id (lists.ids[k]'s list at its id); near: the collision's short lists.
std::vector<std::vector<std::int64_t>> by_id(const bench::GpuLists& lists, bool near = false) {
  std::vector<std::vector<std::int64_t>> out(lists.ids.size());
  for (std::size_t k = 0; k < lists.ids.size(); ++k)
    out[std::size_t(lists.ids[k])] = near ? lists.near_neighbours[k] : lists.neighbours[k];
  return out;
}

// Every particle's list holds no duplicate, every sure pair and only maybe pairs.
void expect_matches_brute_force(const std::vector<std::vector<std::int64_t>>& gpu,
                                const BruteLists& brute, const std::string& what) {
  ASSERT_EQ(gpu.size(), brute.sure.size()) << what;
  long wrong = 0, listed = 0;
  for (std::size_t id = 0; id < gpu.size(); ++id) {
    std::vector<std::int64_t> set = gpu[id];
    std::sort(set.begin(), set.end());
    listed += long(set.size());
    const bool unique = std::adjacent_find(set.begin(), set.end()) == set.end();
    const bool has_sure =
        std::includes(set.begin(), set.end(), brute.sure[id].begin(), brute.sure[id].end());
    const bool only_maybe =
        std::includes(brute.maybe[id].begin(), brute.maybe[id].end(), set.begin(), set.end());
    if (unique && has_sure && only_maybe) continue;
    if (++wrong <= 5)
      ADD_FAILURE() << what << ": particle id " << id << " lists " << set.size() << " (unique "
                    << unique << ", every pair within the radius " << has_sure
                    << ", none beyond it " << only_maybe << "); brute force "
                    << brute.sure[id].size() << " to " << brute.maybe[id].size();
  }
  EXPECT_EQ(wrong, 0) << what;
  std::cout << "  " << what << ": " << double(listed) / double(gpu.size())
            << " neighbours per particle, " << wrong << " lists wrong\n";
}

// Several builds' lists of one state (by id, as by_id gives them), named, and the radius
// they list within.
struct Builds {
  std::vector<std::vector<std::vector<std::int64_t>>> lists;
  std::vector<std::string> names;
  double radius = 0;
};

// Every build lists as the first, entry for entry (the same walk), and the first holds
// brute force's set.
void expect_alike_and_brute_force(const Builds& b, const ParticleSet& p, const StageConstants& k,
                                  const std::string& what) {
  for (std::size_t v = 1; v < b.lists.size(); ++v)
    EXPECT_TRUE(b.lists[v] == b.lists[0])
        << what << ": " << b.names[v] << " differs from " << b.names[0];
  expect_matches_brute_force(b.lists[0], brute_force_lists(p, b.radius, k),
                             what + ", " + b.names[0]);
}

// Every builder in both forms on one state, its lists and, for the builders that write
// them on an engine that has them (a case with the collision), its short lists.
void check_builders(const Case& c, const std::string& what) {
  SolverOptions with_short_list;
  with_short_list.engine = "list-lanes4-fusedmin-collision-interleaved";
  ASSERT_TRUE(find_engine(Backend::kCuda, with_short_list.engine).collision_list);
  auto gpu = make_solver(Backend::kCuda, c, with_short_list);
  Builds all, near;
  for (int builder = 0; builder < kListBuilders; ++builder)
    for (bool compact : {true, false}) {
      const bench::GpuLists l = bench::gpu_neighbour_lists(*gpu, ListBuilder(builder), compact);
      const std::string name =
          std::string(list_builder_name(ListBuilder(builder))) + (compact ? " compact" : " 32-bit");
      EXPECT_EQ(l.compact, compact) << what << ": the offsets of this set fit 16 bits";
      all.lists.push_back(by_id(l));
      all.names.push_back(name);
      all.radius = l.radius;
      if (l.near_radius == 0) continue;
      near.lists.push_back(by_id(l, true));
      near.names.push_back(name);
      near.radius = l.near_radius;
    }
  // After the builds: their sorts marked any particle outside the grid inactive.
  const ParticleSet& p = gpu->host_particles();
  const std::vector<std::size_t> where = index_by_id(p);
  for (std::size_t id = 0; id < all.lists[0].size(); ++id) {
    if (p.type[where[id]] != kInactive) continue;
    EXPECT_TRUE(all.lists[0][id].empty()) << what << ": inactive particle id " << id << " lists";
  }
  const StageConstants k = make_stage_constants(c.physics);
  expect_alike_and_brute_force(all, p, k, what);
  if (!c.physics.collision) return;
  // The threads, staged threads and both rows builders, in both forms.
  ASSERT_EQ(near.lists.size(), 8u) << what << ": builders that wrote the collision's short list";
  expect_alike_and_brute_force(near, p, k, what + ", the collision's short list");
}

TEST_F(GpuListBuild, EveryBuilderListsBruteForceNeighboursOnViolentDamBreaks) {
  // dambreak_2d: 5,000 of its 15,000 steps (t ~ 0.33 s); dambreak_small: 2,500 steps.
  check_builders(violent_case("dambreak_2d.toml", 5000), "dambreak_2d, step 5000");
  check_builders(violent_case("dambreak_small.toml", 2500), "dambreak_small, step 2500");
}

TEST_F(GpuListBuild, EveryBuilderListsBruteForceNeighboursOnCrowdedRandomSets) {
  for (int dim : {2, 3}) {
    const auto seed = testing::fresh_seed();
    check_builders(crowded_random_case(dim, seed),
                   std::to_string(dim) + "D crowded random seed=" + std::to_string(seed));
  }
}

// The GPU's stable radix sort by bucket and the CPU's counting sort give one order on
// a violent-phase state shuffled first (so the sort has work to do).
TEST_F(GpuListBuild, SortByBucketMatchesCpuOrderOnShuffledViolentDamBreaks) {
  for (const auto& [name, steps] :
       {std::pair{"dambreak_2d.toml", 5000}, std::pair{"dambreak_small.toml", 2500}}) {
    SCOPED_TRACE(name);
    Case c = violent_case(name, steps);
    std::vector<std::size_t> order(c.particles.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::shuffle(order.begin(), order.end(), std::mt19937(testing::fresh_seed()));
    c.particles.reorder(order);
    Solver cpu(c, {});
    auto gpu = make_solver(Backend::kCuda, c, {});
    cpu.sort();
    gpu->sort();
    EXPECT_EQ(cpu.host_particles().id, gpu->host_particles().id);
  }
}

}  // namespace
}  // namespace mps

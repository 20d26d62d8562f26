// Halo volume of the two decompositions on a case's initial particles, serially (no MPI):
// for each rank count, slabs against bisection, the halo copies per rank (max and total,
// as HaloExchange builds them: the active particles of other boxes within one bucket of
// a rank's box), the peers per rank (max) and the load imbalance (max work / mean work,
// fluid 3, wall and dummy 1).
// usage: mpsflow-halo-volume CASE.toml [RANKS ...] [--set key=value ...] [--boxes]
// (default ranks 4 8 16; --boxes: each decomposition's boxes and work after the table)
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

#include "mpi/decomposition.hpp"
#include "mps/case.hpp"

namespace {

struct Row {
  long halo_max = 0, halo_total = 0;
  std::size_t peers_max = 0;
  double imbalance = 0;
};

Row measure(const mps::Decomposition& d, const mps::ParticleSet& p, const mps::GridGeometry& g) {
  Row row;
  const std::vector<long> halo = mps::halo_counts(p, d, g);
  row.halo_max = *std::max_element(halo.begin(), halo.end());
  row.halo_total = std::accumulate(halo.begin(), halo.end(), 0L);
  const std::vector<long> work = d.rank_work(mps::bucket_work(p, g), g);
  const double mean = double(std::accumulate(work.begin(), work.end(), 0L)) / d.ranks();
  row.imbalance = double(*std::max_element(work.begin(), work.end())) / mean;
  for (int r = 0; r < d.ranks(); ++r) row.peers_max = std::max(row.peers_max, d.peers(r).size());
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CASE.toml [RANKS ...] [--set key=value ...]\n", argv[0]);
    return 1;
  }
  std::vector<int> ranks;
  std::vector<std::string> overrides;
  bool boxes = false;
  for (int k = 2; k < argc; ++k) {
    if (std::strcmp(argv[k], "--boxes") == 0) {
      boxes = true;
    } else if (std::strcmp(argv[k], "--set") == 0 && k + 1 < argc) {
      overrides.emplace_back(argv[++k]);
    } else {
      ranks.push_back(std::atoi(argv[k]));
    }
  }
  if (ranks.empty()) ranks = {4, 8, 16};
  try {
    const mps::Case c = mps::load_case(argv[1], overrides);
    const mps::BucketGrid grid(c.physics);
    const mps::GridGeometry& g = grid.geometry();
    const std::vector<long> work = mps::bucket_work(c.particles, g);
    std::printf("%s: %zu particles (%zu fluid), %s\n\n", argv[1], c.particles.size(),
                c.particles.count(mps::kFluid), grid.describe().c_str());
    std::printf(
        "| ranks | decomposition | halo max / rank | halo total | peers max | max work / mean |\n");
    std::printf("|---:|---|---:|---:|---:|---:|\n");
    for (int n : ranks) {
      for (mps::DecompositionKind kind :
           {mps::DecompositionKind::kSlabs, mps::DecompositionKind::kBisection}) {
        const Row row = measure(mps::Decomposition::make(kind, work, g, n), c.particles, g);
        std::printf("| %d | %s | %ld | %ld | %zu | %.3f |\n", n, mps::to_string(kind), row.halo_max,
                    row.halo_total, row.peers_max, row.imbalance);
      }
    }
    if (boxes) {
      for (int n : ranks) {
        for (mps::DecompositionKind kind :
             {mps::DecompositionKind::kSlabs, mps::DecompositionKind::kBisection}) {
          const mps::Decomposition d = mps::Decomposition::make(kind, work, g, n);
          std::printf("\n%d ranks, %s: %s\n", n, mps::to_string(kind),
                      d.describe(d.rank_work(work, g)).c_str());
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}

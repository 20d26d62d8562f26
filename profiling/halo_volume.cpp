// Halo volume of the two decompositions on a case's particles, serially (no MPI):
// for each rank count, slabs against bisection, the halo copies per rank (max and total,
// as HaloExchange builds them: the active particles of other boxes within one bucket of
// a rank's box), the peers per rank (max) and the load imbalance (max work / mean work,
// fluid 3, wall and dummy 1).
// usage: mpsflow-halo-volume CASE.toml [RANKS ...] [--set key=value ...] [--boxes]
//                            [--particles CHECKPOINT.h5]
// (default ranks 4 8 16; --boxes: each decomposition's boxes and work after the table;
// --particles: a checkpoint's particles instead of the generated ones, e.g. of the flow's
// violent phase, where the decompositions are re-made from the moved particles' work as
// the runs' rebalance makes them)
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

#include "mpi/decomposition.hpp"
#include "mps/case.hpp"
#include "mps/io.hpp"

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
    std::fprintf(stderr,
                 "usage: %s CASE.toml [RANKS ...] [--set key=value ...] [--boxes] "
                 "[--particles CHECKPOINT.h5]\n",
                 argv[0]);
    return 1;
  }
  std::vector<int> ranks;
  std::vector<std::string> overrides;
  std::string checkpoint;
  bool boxes = false;
  for (int k = 2; k < argc; ++k) {
    if (std::strcmp(argv[k], "--boxes") == 0) {
      boxes = true;
    } else if (std::strcmp(argv[k], "--set") == 0 && k + 1 < argc) {
      overrides.emplace_back(argv[++k]);
    } else if (std::strcmp(argv[k], "--particles") == 0 && k + 1 < argc) {
      checkpoint = argv[++k];
    } else if (argv[k][0] == '-' || std::atoi(argv[k]) < 1) {
      std::fprintf(stderr, "%s: unknown option or bad rank count '%s'\n", argv[0], argv[k]);
      return 1;
    } else {
      ranks.push_back(std::atoi(argv[k]));
    }
  }
  if (ranks.empty()) ranks = {4, 8, 16};
  try {
    mps::Case c = mps::load_case(argv[1], overrides);
    std::string at = "initial particles";
    if (!checkpoint.empty()) {
      mps::CheckpointState state;
      mps::read_checkpoint(checkpoint, c.particles, state);
      at = checkpoint + " (step " + std::to_string(state.step) +
           ", t = " + std::to_string(state.time) + " s)";
    }
    const mps::BucketGrid grid(c.physics);
    const mps::GridGeometry& g = grid.geometry();
    const std::vector<long> work = mps::bucket_work(c.particles, g);
    std::printf("%s, %s: %zu particles (%zu fluid), %s\n\n", argv[1], at.c_str(),
                c.particles.size(), c.particles.count(mps::kFluid), grid.describe().c_str());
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

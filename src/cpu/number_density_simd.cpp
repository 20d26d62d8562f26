#include "cpu/number_density_simd.hpp"

#include "mps/params.hpp"

namespace mps {
namespace {

// Positions and whether each particle is active; no values.
void fill_positions(const ParticleView& p, CandidateSoa& soa) {
  fill_soa(
      p, soa, 0, [&](int i) { return is_active(p.type[i]); }, [](int, CandidateSoa&) {});
}

// Each target sums over its bucket's staged candidates (staged_candidates.hpp).
template <class W>
void density_rows(const ParticleView& p, const StageConstants& k, const BucketView& g,
                  const CandidateSoa& soa) {
  const real re = k.re_density;
#pragma omp parallel
  {
    Staged staged;
#pragma omp for schedule(runtime)
    for (int b = 0; b < g.num_buckets; ++b) {
      const Bucket& target = g.buckets[b];
      if (target.count == 0) continue;
      stage_bucket(g, target, soa, 0, staged);
      const int m = staged.size();
      const real *x = staged.x.data(), *y = staged.y.data(), *z = staged.z.data();
      const unsigned char* active = staged.counts.data();
      for (int i = target.first; i < target.first + target.count; ++i) {
        if (!has_own_density(p.type[i])) continue;
        const real xi = soa.x[i], yi = soa.y[i], zi = soa.z[i];
        real acc = 0;
#pragma omp simd reduction(+ : acc)
        for (int j = 0; j < m; ++j) {
          const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
          acc += density_pair<W>(dx * dx + dy * dy + dz * dz, active[j] != 0, re);
        }
        p.number_density[i] = acc;
        p.pressure[i] = pressure_from_density(acc, k);
      }
    }
  }
}

}  // namespace

void number_density_simd(Scheme scheme, const ParticleView& p, const StageConstants& k,
                         const BucketView& grid, CandidateSoa& soa) {
  fill_positions(p, soa);
  if (scheme == Scheme::kPFlow)
    density_rows<PFlowWeights>(p, k, grid, soa);
  else
    density_rows<TextbookWeights>(p, k, grid, soa);
}

}  // namespace mps

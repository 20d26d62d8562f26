#include "cpu/number_density_simd.hpp"

#include "mps/params.hpp"
#include "mps/solver.hpp"

namespace mps {
namespace {

void fill_soa(const ParticleView& p, SoaPositions& soa) {
  const std::size_t n = std::size_t(p.n);
  soa.x.resize(n);
  soa.y.resize(n);
  soa.z.resize(n);
  soa.active.resize(n);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < p.n; ++i) {
    soa.x[i] = p.pos[i].x;
    soa.y[i] = p.pos[i].y;
    soa.z[i] = p.pos[i].z;
    soa.active[i] = is_active(p.type[i]);
  }
}

// Row r of bucket b: its three x-neighbours, consecutive buckets, one particle range.
void row_range(const Bucket* buckets, const Bucket& b, int r, int& begin, int& end) {
  begin = end = 0;
  const int centre = b.neighbour[3 * r + 1];
  if (centre < 0) return;
  const int left = b.neighbour[3 * r] < 0 ? centre : b.neighbour[3 * r];
  const int right = b.neighbour[3 * r + 2] < 0 ? centre : b.neighbour[3 * r + 2];
  begin = buckets[left].first;
  end = buckets[right].first + buckets[right].count;
}

// Each bucket copies its 27 neighbours' candidates (9 row ranges) into one contiguous
// buffer, the CPU's analogue of the GPU's shared-memory staging, so each target's inner
// loop is a single long unit-stride SIMD reduction.
template <class W>
void density_rows(const ParticleView& p, const StageConstants& k, const BucketView& g,
                  const SoaPositions& soa) {
  const real re = k.re_density;
  const int rows = g.stencil / 3;
#pragma omp parallel
  {
    std::vector<real> bx, by, bz;
    std::vector<unsigned char> ba;
#pragma omp for schedule(runtime)
    for (int b = 0; b < g.num_buckets; ++b) {
      const Bucket& target = g.buckets[b];
      if (target.count == 0) continue;
      bx.clear();
      by.clear();
      bz.clear();
      ba.clear();
      for (int r = 0; r < rows; ++r) {
        int begin = 0, end = 0;
        row_range(g.buckets, target, r, begin, end);
        bx.insert(bx.end(), soa.x.begin() + begin, soa.x.begin() + end);
        by.insert(by.end(), soa.y.begin() + begin, soa.y.begin() + end);
        bz.insert(bz.end(), soa.z.begin() + begin, soa.z.begin() + end);
        ba.insert(ba.end(), soa.active.begin() + begin, soa.active.begin() + end);
      }
      const int m = static_cast<int>(bx.size());
      const real *x = bx.data(), *y = by.data(), *z = bz.data();
      const unsigned char* active = ba.data();
      for (int i = target.first; i < target.first + target.count; ++i) {
        if (!soa.active[i]) continue;
        const real xi = soa.x[i], yi = soa.y[i], zi = soa.z[i];
        real acc = 0;
#pragma omp simd reduction(+ : acc)
        for (int j = 0; j < m; ++j) {
          const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
          acc += density_pair<W>(dx * dx + dy * dy + dz * dz, active[j] != 0, re);
        }
        p.number_density[i] = acc;
        p.pressure[i] = p.type[i] == kDummy ? real(0) : pressure_from_density(acc, k);
      }
    }
  }
}

}  // namespace

void number_density_simd(Scheme scheme, const ParticleView& p, const StageConstants& k,
                         const BucketView& grid, SoaPositions& soa) {
  fill_soa(p, soa);
  if (scheme == Scheme::kPFlow)
    density_rows<PFlowWeights>(p, k, grid, soa);
  else
    density_rows<TextbookWeights>(p, k, grid, soa);
}

}  // namespace mps

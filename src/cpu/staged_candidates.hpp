// What the CPU's SIMD passes (number_density_simd.cpp, momentum_simd.cpp) share: per-
// particle SoA copies and their staging. A target bucket's candidates are the 9 row
// ranges of its 3x3x3 buckets; each bucket copies them into contiguous buffers, the
// CPU's analogue of the GPU's shared-memory staging, so that each target's inner loop
// is one long unit-stride SIMD reduction.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

#include "mps/real.hpp"
#include "physics/particle_view.hpp"

namespace mps {

// Per-particle SoA copies a pass reads: positions, whether the particle counts as a
// neighbour of the stage, and up to three values (velocity or pressure; none for the
// density).
struct CandidateSoa {
  std::vector<real> x, y, z, a, b, c;
  std::vector<unsigned char> counts;
  // counts as 1 or 0 of the positions' width, for the fixed-width blocks of near_rows.hpp
  // (GCC does not vectorise them with mixed widths)
  std::vector<real> count_mask;
};

// Lanes of the passes that sum straight from the SoA in fixed-width blocks: the SoA holds this many
// zeros past its last particle, so that a block may read past a range's end, and masks them.
constexpr int kSoaLanes = 8;

// The SoA of every particle: positions, counts(i), and values(i, s) writes num_values of
// s.a, s.b, s.c. Only particles in buckets are candidates, so inactive ones are never read.
template <class Counts, class Values>
void fill_soa(const ParticleView& p, CandidateSoa& s, int num_values, Counts counts,
              Values values) {
  const std::size_t n = std::size_t(p.n);
  std::array<std::vector<real>*, 6> all{&s.x, &s.y, &s.z, &s.a, &s.b, &s.c};
  for (int f = 0; f < 3 + num_values; ++f) {
    all[f]->resize(n + kSoaLanes);
    std::fill(all[f]->begin() + p.n, all[f]->end(), real(0));
  }
  s.counts.resize(n);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < p.n; ++i) {
    s.x[i] = p.pos[i].x;
    s.y[i] = p.pos[i].y;
    s.z[i] = p.pos[i].z;
    s.counts[i] = counts(i);
    values(i, s);
  }
}

// s.count_mask from s.counts, zero in the padding: for the passes that read it
// (near_rows.hpp's), not every fill.
inline void fill_count_mask(CandidateSoa& s) {
  const int n = int(s.counts.size());
  s.count_mask.resize(std::size_t(n) + kSoaLanes);
  std::fill(s.count_mask.begin() + n, s.count_mask.end(), real(0));
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) s.count_mask[i] = s.counts[i] ? real(1) : real(0);
}

// Row r of bucket b: its three x-neighbours, consecutive buckets, one particle range
// [begin, end) (empty where the row's centre bucket is missing).
inline void row_range(const Bucket* buckets, const Bucket& b, int r, int& begin, int& end) {
  begin = end = 0;
  const int centre = b.neighbour[3 * r + 1];
  if (centre < 0) return;
  const int left = b.neighbour[3 * r] < 0 ? centre : b.neighbour[3 * r];
  const int right = b.neighbour[3 * r + 2] < 0 ? centre : b.neighbour[3 * r + 2];
  begin = buckets[left].first;
  end = buckets[right].first + buckets[right].count;
}

// One bucket's candidates, gathered from the SoA.
struct Staged {
  std::vector<real> x, y, z, a, b, c;
  std::vector<unsigned char> counts;
  int size() const { return int(x.size()); }
};

// Stages the candidates of target: positions, counts and num_values of a, b, c.
inline void stage_bucket(const BucketView& g, const Bucket& target, const CandidateSoa& s,
                         int num_values, Staged& out) {
  std::array<std::vector<real>*, 6> to{&out.x, &out.y, &out.z, &out.a, &out.b, &out.c};
  std::array<const std::vector<real>*, 6> from{&s.x, &s.y, &s.z, &s.a, &s.b, &s.c};
  for (auto* v : to) v->clear();
  out.counts.clear();
  for (int r = 0; r < g.stencil / 3; ++r) {
    int begin = 0, end = 0;
    row_range(g.buckets, target, r, begin, end);
    for (int f = 0; f < 3 + num_values; ++f)
      to[f]->insert(to[f]->end(), from[f]->begin() + begin, from[f]->begin() + end);
    out.counts.insert(out.counts.end(), s.counts.begin() + begin, s.counts.begin() + end);
  }
}

}  // namespace mps

// The CPU passes that sum straight from the SoA, with no staging: each target's
// candidates are the SoA ranges of the bucket rows within a reach of it, summed in
// fixed-width blocks so that short rows vectorise too.
#pragma once

#include "cpu/staged_candidates.hpp"
#include "neighbour/bucket_grid.hpp"

namespace mps {

// The SoA ranges of the bucket rows that can hold a particle within `reach` of r, a
// position in bucket b: along each axis the neighbour bucket on a side is needed only
// where r lies within reach of that face (x is the fastest bucket index, so a row's
// needed buckets are one contiguous range).
struct NearRows {
  int begin[9], end[9];
  int count = 0;
};
inline NearRows near_rows(const BucketView& g, const GridGeometry& geo, int b, Vec3 r, real reach) {
  const int ix = b % geo.nx, iy = (b / geo.nx) % geo.ny, iz = b / (geo.nx * geo.ny);
  const real side = real(1) / geo.inv_side;
  const auto span = [&](real x, real origin, int i, int& lo, int& hi) {
    const real f = (x - origin) * geo.inv_side - real(i);  // where r sits in its bucket, 0..1
    lo = f * side < reach ? -1 : 0;
    hi = (real(1) - f) * side < reach ? 1 : 0;
  };
  int x0, x1, y0, y1, z0 = 0, z1 = 0;
  span(r.x, geo.origin_x, ix, x0, x1);
  span(r.y, geo.origin_y, iy, y0, y1);
  const bool three_d = g.stencil == 27;
  if (three_d) span(r.z, geo.origin_z, iz, z0, z1);
  const Bucket& target = g.buckets[b];
  NearRows rows;
  for (int dz = z0; dz <= z1; ++dz)
    for (int dy = y0; dy <= y1; ++dy) {
      const int row = 3 * ((three_d ? dz + 1 : 0) * 3 + dy + 1);
      int first = -1, last = -1;
      for (int dx = x0; dx <= x1; ++dx) {
        const int nb = target.neighbour[row + dx + 1];
        if (nb < 0) continue;
        if (first < 0) first = g.buckets[nb].first;
        last = g.buckets[nb].first + g.buckets[nb].count;
      }
      if (first >= 0 && last > first) {
        rows.begin[rows.count] = first;
        rows.end[rows.count++] = last;
      }
    }
  return rows;
}

// pair(acc, l, j, inside) for every j of the rows, in blocks of kSoaLanes: each block one
// fixed-width SIMD loop, lane l = j - block start, the lanes past a row's end given
// inside = false (the SoA's padding makes their loads safe), so that short rows
// vectorise too. Acc holds per-lane sums.
template <class Acc, class Pair>
void sum_rows(const NearRows& rows, Acc& acc, Pair pair) {
  for (int r = 0; r < rows.count; ++r) {
    const int stop = rows.end[r];
    for (int j0 = rows.begin[r]; j0 < stop; j0 += kSoaLanes) {
#pragma omp simd
      for (int l = 0; l < kSoaLanes; ++l) pair(acc, l, j0 + l, j0 + l < stop);
    }
  }
}

// For every particle i the term applies to: term.finish(i, self, sum(i, self, rows)),
// rows: the SoA rows within reach of i; buckets over the OpenMP threads.
template <class Term, class Sum>
void for_each_target_near(const Term& term, const BucketView& g, const GridGeometry& geo,
                          real reach, const CandidateSoa& s, Sum sum) {
#pragma omp parallel for schedule(runtime)
  for (int b = 0; b < g.num_buckets; ++b) {
    const Bucket& target = g.buckets[b];
    for (int i = target.first; i < target.first + target.count; ++i) {
      if (!term.applies(i)) continue;
      const auto self = term.self(i);
      const Vec3 r{s.x[i], s.y[i], s.z[i]};
      term.finish(i, self, sum(i, self, near_rows(g, geo, b, r, reach)));
    }
  }
}

// Per-lane sums of a vector (sum_rows' Acc), added up at the end.
struct LaneSums3 {
  real x[kSoaLanes] = {}, y[kSoaLanes] = {}, z[kSoaLanes] = {};
  Vec3 total() const {
    Vec3 t{};
    for (int l = 0; l < kSoaLanes; ++l) t += Vec3{x[l], y[l], z[l]};
    return t;
  }
};

}  // namespace mps

// The candidates of a particle's 27 (2D: 9) neighbour buckets as contiguous row ranges:
// the x-neighbours of a bucket are consecutive bucket numbers, so after the sort each
// row of three buckets is one contiguous particle range. Shared by the thread and warp
// engines and the thread list builder, so all visit candidates in one order (rows in
// turn, particles ascending).
#pragma once

#include <cuda_runtime.h>

#include "device_buckets.cuh"

namespace mps::cuda {

// Row r's range [begin, end) of bucket b (r < g.stencil / 3: dy fastest, then dz), empty
// past the grid edge: the row's buckets are the centre's x-neighbours, those inside.
__device__ __forceinline__ void row_range(const DeviceBuckets& g, int b, int r, int& begin,
                                          int& end) {
  const int ix = b % g.nx, iy = (b / g.nx) % g.ny, iz = b / (g.nx * g.ny);
  const int dy = r % 3 - 1, dz = g.stencil == 27 ? r / 3 - 1 : 0;
  begin = end = 0;
  if (iy + dy < 0 || iy + dy >= g.ny || iz + dz < 0 || iz + dz >= g.nz) return;
  const int centre = b + g.nx * (dy + g.ny * dz);
  const int left = ix > 0 ? centre - 1 : centre;
  const int right = ix < g.nx - 1 ? centre + 1 : centre;
  begin = g.first[left];
  end = g.first[right] + g.count[right];
}

// The 9 ranges (3 in 2D) of bucket b's rows, empty past the grid edge.
__device__ __forceinline__ void row_ranges(const DeviceBuckets& g, int b, int (&begin)[9],
                                           int (&end)[9]) {
  const int rows = g.stencil / 3;
#pragma unroll
  for (int r = 0; r < 9; ++r) {
    begin[r] = end[r] = 0;
    if (r < rows) row_range(g, b, r, begin[r], end[r]);
  }
}

// visit(j) for every candidate j of a particle in bucket b, in row order.
template <class Visit>
__device__ __forceinline__ void for_each_candidate(const DeviceBuckets& g, int b, Visit visit) {
  int row_begin[9], row_end[9];
  row_ranges(g, b, row_begin, row_end);
#pragma unroll
  for (int r = 0; r < 9; ++r)
    for (int j = row_begin[r]; j < row_end[r]; ++j) visit(j);
}

// Where a particle lies in its bucket b, for near_row_range: the bucket's place in the
// grid and the particle's offset from its low corner, in sides, as the sort's keys placed
// it. Taken once a particle.
struct BucketPlace {
  int b, ix, iy, iz;
  real fx, fy, fz;
};
__device__ __forceinline__ BucketPlace place_in_bucket(const DeviceBuckets& g, int b,
                                                       const Vec4& p) {
  const int ix = b % g.nx, iy = (b / g.nx) % g.ny, iz = b / (g.nx * g.ny);
  return {b,
          ix,
          iy,
          iz,
          (p.x - g.origin.x) * g.inv_side - real(ix),
          (p.y - g.origin.y) * g.inv_side - real(iy),
          (p.z - g.origin.z) * g.inv_side - real(iz)};
}

// Row r's candidates of the particle placed at q that may lie within the bucket side of
// it: of the row only the x slices (the sort's keys) that the side reaches, none where it
// reaches no part of the row; the whole row where slice_first is not set (the particles
// no longer at the sort's positions).
__device__ __forceinline__ void near_row_range(const DeviceBuckets& g, const BucketPlace& q, int r,
                                               int& begin, int& end) {
  if (g.slice_first == nullptr) return row_range(g, q.b, r, begin, end);
  constexpr int kS = kSlicesPerBucket;
  const int dy = r % 3 - 1, dz = g.stencil == 27 ? r / 3 - 1 : 0;
  begin = end = 0;
  if (q.iy + dy < 0 || q.iy + dy >= g.ny || q.iz + dz < 0 || q.iz + dz >= g.nz) return;
  // The row's nearest y and z from the particle (0 along its own row), in sides, not
  // below 0 where rounding put it a hair outside its bucket.
  const real ey = dy == 0 ? real(0) : fmax(dy < 0 ? q.fy : real(1) - q.fy, real(0));
  const real ez = dz == 0 ? real(0) : fmax(dz < 0 ? q.fz : real(1) - q.fz, real(0));
  // The side squared and a margin for the rounding of the keys and of this window (1e-3
  // of a side against float errors of about 1e-6).
  const real h2 = real(1.002) - ey * ey - ez * ez;
  if (h2 <= real(0)) return;
  const real h = sqrt(h2);
  // The row's slices counted from its left bucket's first; the particle at kS (1 + fx).
  const int lo = max(int(floor(real(kS) * (real(1) + q.fx - h))), q.ix > 0 ? 0 : kS);
  const int hi =
      min(int(floor(real(kS) * (real(1) + q.fx + h))), q.ix < g.nx - 1 ? 3 * kS - 1 : 2 * kS - 1);
  if (lo > hi) return;
  const int left = (q.b + g.nx * (dy + g.ny * dz) - 1) * kS;  // may be -kS: lo >= kS then
  begin = g.slice_first[left + lo];
  end = g.slice_first[left + hi + 1];
}

// visit(j) for the candidates of the particle at p in bucket b that may lie within the
// bucket side of it (near_row_range), in for_each_candidate's order: about half of the 27
// buckets' candidates right after a sort.
template <class Visit>
__device__ __forceinline__ void for_each_candidate_near(const DeviceBuckets& g, int b,
                                                        const Vec4& p, Visit visit) {
  if (g.slice_first == nullptr) return for_each_candidate(g, b, visit);
  const BucketPlace q = place_in_bucket(g, b, p);
  const int rows = g.stencil / 3;
#pragma unroll
  for (int r = 0; r < 9; ++r) {
    int begin = 0, end = 0;
    if (r < rows) near_row_range(g, q, r, begin, end);
    for (int j = begin; j < end; ++j) visit(j);
  }
}

}  // namespace mps::cuda

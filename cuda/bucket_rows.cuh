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

// visit(j) for the candidates of the particle at p in bucket b that may lie within the
// bucket side of it, in for_each_candidate's order: of each row only the x slices (the
// sort's keys) that the side reaches from p, rows it cannot reach skipped. About half of
// the 27 buckets' candidates. Needs the particles at the sort's positions (slice_first
// set); walks whole rows where it is not.
template <class Visit>
__device__ __forceinline__ void for_each_candidate_near(const DeviceBuckets& g, int b,
                                                        const Vec4& p, Visit visit) {
  if (g.slice_first == nullptr) return for_each_candidate(g, b, visit);
  constexpr int kS = kSlicesPerBucket;
  const int ix = b % g.nx, iy = (b / g.nx) % g.ny, iz = b / (g.nx * g.ny);
  // p within its bucket, in sides, as the sort's keys placed it
  const real fx = (p.x - g.origin.x) * g.inv_side - real(ix);
  const real fy = (p.y - g.origin.y) * g.inv_side - real(iy);
  const real fz = (p.z - g.origin.z) * g.inv_side - real(iz);
  // The side and a margin for the rounding of the keys and of this window (1e-3 of a side
  // against float errors of about 1e-6).
  constexpr real kReach2 = real(1.002);
  const int rows = g.stencil / 3;
#pragma unroll
  for (int r = 0; r < 9; ++r) {
    const int dy = r % 3 - 1, dz = g.stencil == 27 ? r / 3 - 1 : 0;
    if (r >= rows || iy + dy < 0 || iy + dy >= g.ny || iz + dz < 0 || iz + dz >= g.nz) continue;
    // The row's nearest y and z from p (0 along the particle's own row), in sides.
    // (not below 0 where rounding put p a hair outside its bucket)
    const real ey = dy == 0 ? real(0) : fmax(dy < 0 ? fy : real(1) - fy, real(0));
    const real ez = dz == 0 ? real(0) : fmax(dz < 0 ? fz : real(1) - fz, real(0));
    const real h2 = kReach2 - ey * ey - ez * ez;
    if (h2 <= real(0)) continue;
    const real h = sqrt(h2);
    // The row's slices counted from its left bucket's first; p lies at kS (1 + fx).
    int lo = int(floor(real(kS) * (real(1) + fx - h)));
    int hi = int(floor(real(kS) * (real(1) + fx + h)));
    lo = max(lo, ix > 0 ? 0 : kS);
    hi = min(hi, ix < g.nx - 1 ? 3 * kS - 1 : 2 * kS - 1);
    if (lo > hi) continue;
    const int left = (b + g.nx * (dy + g.ny * dz) - 1) * kS;  // may be -kS: lo >= kS then
    const int end = g.slice_first[left + hi + 1];
    for (int j = g.slice_first[left + lo]; j < end; ++j) visit(j);
  }
}

}  // namespace mps::cuda

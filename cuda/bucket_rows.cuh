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

}  // namespace mps::cuda

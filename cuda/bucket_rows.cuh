// The candidates of a particle's 27 (2D: 9) neighbour buckets as contiguous row ranges:
// the x-neighbours of a bucket are consecutive bucket numbers, so after the sort each
// row of three buckets is one contiguous particle range. Shared by the thread and warp
// engines and the thread list builder, so all visit candidates in one order (rows in
// turn, particles ascending).
#pragma once

#include <cuda_runtime.h>

#include "device_buckets.cuh"

namespace mps::cuda {

// Row r's range [begin, end) of bucket b (r < g.stencil / 3), empty past the grid edge.
__device__ __forceinline__ void row_range(const DeviceBuckets& g, int b, int r, int& begin,
                                          int& end) {
  const int* nbr = g.neighbours + 27 * b + 3 * r;
  begin = end = 0;
  const int centre = nbr[1];
  if (centre < 0) return;
  const int left = nbr[0] < 0 ? centre : nbr[0];
  const int right = nbr[2] < 0 ? centre : nbr[2];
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

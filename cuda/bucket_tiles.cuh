// Shared-memory bucket tiles, the paper's staging generalised from one bucket to a run
// of consecutive buckets along x. After the sort by bucket, the 3x3 (2D: 3) neighbour
// rows of such a run are each one contiguous range of particles, so a block stages them
// with coalesced loads; each of the run's particles then sweeps its own 27 buckets, a
// contiguous sub-range of every staged row. The runs are cut after each sort
// (BucketTiles) so that each holds about one block of particles: fixed runs left four
// of five lanes idle in the dam break's sparse rows. A tile whose rows outgrow
// the staging buffer stages them in chunks; the candidates are visited in the same
// order either way (rows in turn, particles ascending), so results do not depend on the
// buffer's size.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>

#include "device_buckets.cuh"

namespace mps::cuda {

constexpr int kTileBuckets = 16;          // the most buckets along x in a tile
constexpr int kTileParticles = 128;       // a tile is cut before it holds more
constexpr int kTileRows = 9;              // neighbour rows of a 3D tile (3 in 2D)
constexpr int kTileStagingBytes = 32768;  // shared memory a tile stages at a time

// Dynamic shared memory of a tile kernel staging Other: whole elements only.
template <class Other>
constexpr std::size_t tile_staging_bytes() {
  return kTileStagingBytes / sizeof(Other) * sizeof(Other);
}

// A tile's layout, in shared memory: the particles it owns, and for every neighbour row
// the global particle index of each bucket edge and where the row starts in the buffer.
struct TileLayout {
  int own_begin, own_end;                 // the tile's own particles (a contiguous range)
  int x0, lo_x;                           // the tile's first bucket x; the rows' first x
  int rows;                               // 9 in 3D, 3 in 2D
  int staged_total;                       // candidates of all rows
  int row_stage[kTileRows + 1];           // buffer index of each row's first candidate
  int row_valid[kTileRows];               // the row lies inside the grid
  int edge[kTileRows][kTileBuckets + 3];  // global start of bucket lo_x + k of the row
};

// Threads of the block fill the layout of tile blockIdx.x (an empty one past the tiles
// cut); ends with __syncthreads.
__device__ inline void plan_tile(const DeviceBuckets& g, TileLayout& t) {
  if (int(blockIdx.x) >= *g.tiles.count) {
    if (threadIdx.x == 0) t.own_begin = t.own_end = 0;
    __syncthreads();
    return;
  }
  const int4 tile = g.tiles.tile[blockIdx.x];
  const int row = tile.x, x0 = tile.y, x1 = tile.z;  // buckets [x0, x1) of the row
  const int iy = row % g.ny, iz = row / g.ny;
  const int lo_x = max(x0 - 1, 0), hi_x = min(x1, g.nx - 1);  // inclusive
  const int width = hi_x - lo_x + 1;
  const int rows = g.stencil / 3;
  const int r = int(threadIdx.x);
  if (r < rows) {
    const int dy = r % 3 - 1, dz = rows == 9 ? r / 3 - 1 : 0;
    const int jy = iy + dy, jz = iz + dz;
    const bool valid = jy >= 0 && jy < g.ny && jz >= 0 && jz < g.nz;
    t.row_valid[r] = valid;
    const int b = lo_x + g.nx * (jy + g.ny * jz);
    // Buckets of a row are consecutive, so bucket k ends where k + 1 begins (first has
    // a sentinel entry past the last bucket).
    for (int k = 0; k <= width; ++k) t.edge[r][k] = valid ? g.first[b + k] : 0;
  }
  if (r == 0) {
    const int own = x0 + g.nx * row;
    t.own_begin = g.first[own];
    t.own_end = g.first[own + (x1 - x0)];
    t.x0 = x0;
    t.lo_x = lo_x;
    t.rows = rows;
  }
  __syncthreads();
  if (r == 0) {
    int total = 0;
    for (int k = 0; k < rows; ++k) {
      t.row_stage[k] = total;
      if (t.row_valid[k]) total += t.edge[k][width] - t.edge[k][0];
    }
    t.row_stage[rows] = total;
    t.staged_total = total;
  }
  __syncthreads();
}

// The global index of the m-th staged candidate.
__device__ __forceinline__ int staged_global(const TileLayout& t, int m) {
  int r = 0;
  while (t.row_stage[r + 1] <= m) ++r;
  return t.edge[r][0] + (m - t.row_stage[r]);
}

// Row r's candidates of a particle in bucket column x: global [begin, end), empty where
// the row is outside the grid.
__device__ __forceinline__ void candidate_range(const TileLayout& t, const DeviceBuckets& g, int r,
                                                int x, int& begin, int& end) {
  if (!t.row_valid[r]) {
    begin = end = 0;
    return;
  }
  const int left = max(x - 1, 0) - t.lo_x, right = min(x + 1, g.nx - 1) - t.lo_x;
  begin = t.edge[r][left];
  end = t.edge[r][right + 1];
}

// Buffer index of global particle j of row r.
__device__ __forceinline__ int staged_index(const TileLayout& t, int r, int j) {
  return t.row_stage[r] + (j - t.edge[r][0]);
}

// The sweep of one tile by its block: load(j) gives what is staged of particle j;
// start(i) prepares own particle i and says whether it takes part; visit(j, other) adds
// candidate j to the thread's particle; finish(i) stores its result. Every thread of the
// block must call it (it synchronises).
template <class Other, class Load, class Start, class Visit, class Finish>
__device__ __forceinline__ void sweep_tile(const TileLayout& t, const DeviceBuckets& g,
                                           Other* staged, Load load, Start start, Visit visit,
                                           Finish finish) {
  const int capacity = kTileStagingBytes / int(sizeof(Other));
  const int total = t.staged_total;
  const bool once = total <= capacity;
  auto stage = [&](int c0, int len) {
    for (int m = int(threadIdx.x); m < len; m += blockDim.x)
      staged[m] = load(staged_global(t, c0 + m));
  };
  if (once) {
    stage(0, total);
    __syncthreads();
  }
  for (int i0 = t.own_begin; i0 < t.own_end; i0 += blockDim.x) {  // uniform over the block
    const int i = i0 + int(threadIdx.x);
    const bool mine = i < t.own_end && start(i);
    const int x = mine ? g.bucket_of_particle(i) % g.nx : 0;
    for (int c0 = 0; c0 < total; c0 += capacity) {
      const int len = min(capacity, total - c0);
      if (!once) {
        __syncthreads();  // the previous chunk is consumed
        stage(c0, len);
        __syncthreads();
      }
      if (!mine) continue;
      for (int r = 0; r < t.rows; ++r) {
        int begin, end;
        candidate_range(t, g, r, x, begin, end);
        const int first = staged_index(t, r, begin);  // buffer index of candidate begin
        const int lo = max(first, c0), hi = min(first + (end - begin), c0 + len);
#pragma unroll 4
        for (int m = lo; m < hi; ++m) visit(begin + (m - first), staged[m - c0]);
      }
    }
    if (mine) finish(i);
  }
}

}  // namespace mps::cuda

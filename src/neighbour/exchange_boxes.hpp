// Where a particle goes at a decomposed run's rebuild (src/mpi/halo_exchange.cpp): to
// the peer that owns its bucket, or as a halo copy to the peers whose stencils reach it.
// Written once for the host and the GPU (cuda/particle_exchange.cu), so that the two
// decide alike.
#pragma once

#include "mps/real.hpp"
#include "neighbour/bucket_grid.hpp"

namespace mps {

// Buckets [lo, hi) per axis.
struct CellBox {
  int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};

  MPS_HD bool contains(const int* c) const {
    for (int a = 0; a < 3; ++a)
      if (c[a] < lo[a] || c[a] >= hi[a]) return false;
    return true;
  }
  // Whether c lies in this box grown by one bucket on every side (faces, edges, corners).
  MPS_HD bool near(const int* c) const {
    for (int a = 0; a < 3; ++a)
      if (c[a] < lo[a] - 1 || c[a] > hi[a]) return false;
    return true;
  }
  // How many buckets c lies outside the box along the axis where it lies furthest.
  MPS_HD int distance(const int* c) const {
    int d = 0;
    for (int a = 0; a < 3; ++a) {
      const int below = lo[a] - c[a], above = c[a] - (hi[a] - 1);
      d = below > d ? below : d;
      d = above > d ? above : d;
    }
    return d;
  }
};

// Bucket coordinates of a position, each clamped into the grid, so that a particle
// outside it (inactive, or leaving) still has a bucket. Agrees with bucket_of inside.
MPS_HD void clamped_cell(Vec3 r, const GridGeometry& g, int* c) {
  const real f[3] = {(r.x - g.origin_x) * g.inv_side, (r.y - g.origin_y) * g.inv_side,
                     (r.z - g.origin_z) * g.inv_side};
  const int n[3] = {g.nx, g.ny, g.nz};
  for (int a = 0; a < 3; ++a)
    c[a] = !(f[a] >= 0) ? 0 : (f[a] >= real(n[a]) ? n[a] - 1 : static_cast<int>(f[a]));
}

// This rank's box and its peers' (peer[k]: the k-th peer's), as both sides read them.
struct ExchangeBoxes {
  GridGeometry grid;
  CellBox own;
  const CellBox* peer = nullptr;
  int peers = 0;

  // The peer an active particle at r migrates to, -1 when it stays: the owner of its
  // bucket when that is a peer (a particle moves less than a bucket between rebuilds),
  // else the peer whose box lies nearest (strictly nearer than this one), so that passes
  // repeated bring any particle home.
  MPS_HD int destination(Vec3 r) const {
    int c[3];
    clamped_cell(r, grid, c);
    if (own.contains(c)) return -1;
    for (int k = 0; k < peers; ++k)
      if (peer[k].contains(c)) return k;
    int best = own.distance(c), to = -1;
    for (int k = 0; k < peers; ++k) {
      const int d = peer[k].distance(c);
      if (d < best) best = d, to = k;
    }
    return to;
  }
  // Whether an active particle at r, owned here, goes as a halo copy to peer k: it lies
  // in this box's outer layer of buckets and in peer k's box grown by one bucket.
  MPS_HD bool halo_copy_to(Vec3 r, int k) const {
    int c[3];
    clamped_cell(r, grid, c);
    if (!own.contains(c)) return false;
    bool inner = true;
    for (int a = 0; a < 3; ++a) inner = inner && c[a] > own.lo[a] && c[a] < own.hi[a] - 1;
    return !inner && peer[k].near(c);
  }
};

}  // namespace mps

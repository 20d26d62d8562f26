// The bucket grid: cubic buckets of side >= the largest radius over the domain box.
#pragma once

#include <string>
#include <vector>

#include "mps/params.hpp"
#include "mps/real.hpp"
#include "physics/particle_view.hpp"

namespace mps {

// What a device needs to find a particle's bucket: plain numbers, no containers.
struct GridGeometry {
  real origin_x = 0, origin_y = 0, origin_z = 0;
  real inv_side = 1;
  real limit_x = 0, limit_y = 0, limit_z = 0;  // the domain box's upper faces
  int nx = 1, ny = 1, nz = 1;
  int num_buckets() const { return nx * ny * nz; }
};

// Linear bucket number of a position, x fastest; -1 outside the domain box (the grid
// itself, rounded up to whole buckets, reaches a little further).
MPS_HD int bucket_of(Vec3 r, const GridGeometry& g) {
  if (!(r.x < g.limit_x && r.y < g.limit_y && r.z < g.limit_z)) return -1;
  const real fx = (r.x - g.origin_x) * g.inv_side;
  const real fy = (r.y - g.origin_y) * g.inv_side;
  const real fz = (r.z - g.origin_z) * g.inv_side;
  if (!(fx >= 0 && fy >= 0 && fz >= 0)) return -1;  // also rejects NaN
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  if (ix >= g.nx || iy >= g.ny || iz >= g.nz) return -1;
  return ix + g.nx * (iy + g.ny * iz);
}

class BucketGrid {
 public:
  explicit BucketGrid(const PhysicsParams& params);
  const GridGeometry& geometry() const { return geometry_; }
  double side() const { return side_; }
  // The side less the largest radius: how far two particles may close, together, since
  // the sort with their pairs still in neighbouring buckets.
  double skin() const { return side_ - largest_radius_; }
  int num_buckets() const { return geometry_.num_buckets(); }
  int stencil() const { return stencil_; }
  // Buckets with their neighbour lists; first/count are filled by the sort.
  std::vector<Bucket>& buckets() { return buckets_; }
  const std::vector<Bucket>& buckets() const { return buckets_; }
  BucketView view() const { return {buckets_.data(), num_buckets(), stencil_}; }
  std::string describe() const;  // "70 x 14 x 70 buckets of 0.01155 m"

 private:
  GridGeometry geometry_;
  double side_, largest_radius_;
  int stencil_;
  std::vector<Bucket> buckets_;
};

}  // namespace mps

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

// The sort's key of a position: its bucket (x fastest) and, within the bucket, which of
// kSlicesPerBucket equal slices along x it lies in, as bucket * kSlicesPerBucket + slice;
// -1 outside the domain box (the grid itself, rounded up to whole buckets, reaches a
// little further). Sorted by it, each bucket row is ordered by slice, so that the GPU's
// list build reads only the slices of a row that a particle's sphere reaches
// (for_each_candidate_near, cuda/bucket_rows.cuh). The CPU sorts by the same key.
inline constexpr int kSlicesPerBucket = 4;
MPS_HD int sort_key_of(Vec3 r, const GridGeometry& g) {
  if (!(r.x < g.limit_x && r.y < g.limit_y && r.z < g.limit_z)) return -1;
  const real fx = (r.x - g.origin_x) * g.inv_side;
  const real fy = (r.y - g.origin_y) * g.inv_side;
  const real fz = (r.z - g.origin_z) * g.inv_side;
  if (!(fx >= 0 && fy >= 0 && fz >= 0)) return -1;  // also rejects NaN
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  if (ix >= g.nx || iy >= g.ny || iz >= g.nz) return -1;
  // fx - ix is exact (Sterbenz), and so is the product by a power of two.
  const int slice = static_cast<int>((fx - real(ix)) * real(kSlicesPerBucket));
  const int bucket = ix + g.nx * (iy + g.ny * iz);
  return bucket * kSlicesPerBucket + (slice < kSlicesPerBucket ? slice : kSlicesPerBucket - 1);
}

// Linear bucket number of a position, x fastest; -1 outside the domain box.
MPS_HD int bucket_of(Vec3 r, const GridGeometry& g) {
  const int key = sort_key_of(r, g);
  return key < 0 ? -1 : key / kSlicesPerBucket;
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

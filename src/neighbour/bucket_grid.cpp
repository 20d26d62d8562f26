#include "neighbour/bucket_grid.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mps {
namespace {

int cells_along(double lo, double hi, double side) {
  return std::max(1, static_cast<int>(std::ceil((hi - lo) / side - 1e-9)));
}

}  // namespace

BucketGrid::BucketGrid(const PhysicsParams& p) {
  const double largest = std::max({p.re_density, p.re_gradient, p.re_laplacian}) * p.l0;
  largest_radius_ = largest;
  side_ = largest * (1.0 + p.bucket_skin);
  stencil_ = p.dim == 3 ? 27 : 9;
  geometry_.origin_x = real(p.domain_min[0]);
  geometry_.origin_y = real(p.domain_min[1]);
  geometry_.origin_z = p.dim == 3 ? real(p.domain_min[2]) : real(-0.5 * side_);
  geometry_.inv_side = real(1.0 / side_);
  geometry_.nx = cells_along(p.domain_min[0], p.domain_max[0], side_);
  geometry_.ny = cells_along(p.domain_min[1], p.domain_max[1], side_);
  geometry_.nz = p.dim == 3 ? cells_along(p.domain_min[2], p.domain_max[2], side_) : 1;
  geometry_.limit_x = real(p.domain_max[0]);
  geometry_.limit_y = real(p.domain_max[1]);
  geometry_.limit_z = p.dim == 3 ? real(p.domain_max[2]) : real(0.5 * side_);
  const long total = long(geometry_.nx) * geometry_.ny * geometry_.nz;
  if (total > (1L << 30)) throw std::runtime_error("bucket grid too large: " + describe());

  const GridGeometry& g = geometry_;
  buckets_.resize(total);
  for (int iz = 0; iz < g.nz; ++iz)
    for (int iy = 0; iy < g.ny; ++iy)
      for (int ix = 0; ix < g.nx; ++ix) {
        Bucket& b = buckets_[ix + g.nx * (iy + g.ny * iz)];
        int k = 0;
        const int dz_reach = p.dim == 3 ? 1 : 0;
        for (int dz = -dz_reach; dz <= dz_reach; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int jx = ix + dx, jy = iy + dy, jz = iz + dz;
              const bool inside =
                  jx >= 0 && jx < g.nx && jy >= 0 && jy < g.ny && jz >= 0 && jz < g.nz;
              b.neighbour[k++] = inside ? jx + g.nx * (jy + g.ny * jz) : -1;
            }
        for (; k < 27; ++k) b.neighbour[k] = -1;
      }
}

std::string BucketGrid::describe() const {
  std::ostringstream s;
  s << geometry_.nx << " x " << geometry_.ny << " x " << geometry_.nz << " buckets of " << side_
    << " m";
  return s.str();
}

}  // namespace mps

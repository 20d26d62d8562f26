#include "app/solid_force.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "physics/lattice.hpp"

namespace mps {
namespace {

// Fluid and wall particles (those the gradient reads) in cubic cells of side re.
class CellIndex {
 public:
  CellIndex(const ParticleSet& p, double side) : p_(p), inv_(1 / side) {
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == kFluid || p.type[i] == kWall) cells_[key(cell(p.position[i]))].push_back(i);
  }
  // Calls fn(j) for every indexed particle in the 27 cells around x.
  template <class Fn>
  void near(const Vec3& x, Fn&& fn) const {
    const std::array<long, 3> c = cell(x);
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          const auto found = cells_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (found == cells_.end()) continue;
          for (const std::size_t j : found->second) fn(j);
        }
  }

 private:
  std::array<long, 3> cell(const Vec3& x) const {
    return {long(std::floor(x.x * inv_)), long(std::floor(x.y * inv_)),
            long(std::floor(x.z * inv_))};
  }
  static long long key(const std::array<long, 3>& c) {
    return ((long long)(c[0] & 0x1fffff) << 42) | ((long long)(c[1] & 0x1fffff) << 21) |
           (long long)(c[2] & 0x1fffff);
  }
  const ParticleSet& p_;
  double inv_;
  std::unordered_map<long long, std::vector<std::size_t>> cells_;
};

bool in_box(const Vec3& x, const ProbeSpec& s) {
  const double v[3] = {x.x, x.y, x.z};
  for (int k = 0; k < 3; ++k)
    if (v[k] < s.box_min[k] || v[k] > s.box_max[k]) return false;
  return true;
}

Vec3d difference(const Vec3& a, const Vec3& b) {
  return {double(a.x) - b.x, double(a.y) - b.y, double(a.z) - b.z};
}

double gradient_weight(Scheme scheme, double r, double re) {
  return scheme == Scheme::kPFlow ? PFlowWeights::gradient(r, re)
                                  : TextbookWeights::gradient(r, re);
}

}  // namespace

// f_ij = (dim l0^dim / n0) (P_i + P_j) w(r) / r^2 (r_j - r_i) on wall j from fluid i: the
// pressure field integrated with the gradient's sum form whatever form the dynamics use.
// Its fluid-fluid pairs cancel, so the solids carry the whole pressure load (the water's
// weight at rest); the minimum form's pairs do not cancel (-Phat_i sum w r / r^2 is a
// force of i's own), so its wall pairs alone would miss most of the load (a tank at rest
// then carried 131 N of 589 N per metre).
SolidLoad solid_load(const ProbeSpec& s, const ParticleSet& p, const PhysicsParams& physics) {
  const StageConstants k = make_stage_constants(physics);
  const double re = k.re_gradient;
  const double scale = physics.dim * std::pow(physics.l0, physics.dim) / double(k.n0_gradient);
  const CellIndex cells(p, re);
  SolidLoad load;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    cells.near(p.position[i], [&](std::size_t j) {
      if (p.type[j] != kWall || p.body[j] != s.body || !in_box(p.position[j], s)) return;
      const Vec3d d = difference(p.position[j], p.position[i]);
      const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      if (r2 == 0 || r2 >= re * re) return;
      const double r = std::sqrt(r2);
      const double c =
          (double(p.pressure[i]) + p.pressure[j]) * gradient_weight(physics.scheme, r, re);
      const Vec3d f{scale * c / r2 * d[0], scale * c / r2 * d[1], scale * c / r2 * d[2]};
      const Vec3d arm = {p.position[j].x - s.position[0], p.position[j].y - s.position[1],
                         p.position[j].z - s.position[2]};
      for (int a = 0; a < 3; ++a) load.force[a] += f[a];
      load.moment[0] += arm[1] * f[2] - arm[2] * f[1];
      load.moment[1] += arm[2] * f[0] - arm[0] * f[2];
      load.moment[2] += arm[0] * f[1] - arm[1] * f[0];
    });
  }
  return load;
}

}  // namespace mps

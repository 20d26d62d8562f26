#include "case/hydrostatic_start.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "physics/lattice.hpp"

namespace mps {
namespace {

double coordinate(const Vec3& r, int axis) {
  return axis == 0 ? r.x : axis == 1 ? r.y : r.z;
}

void set_coordinate(Vec3& r, int axis, double value) {
  (axis == 0 ? r.x : axis == 1 ? r.y : r.z) = real(value);
}

}  // namespace

void compress_to_hydrostatic(ParticleSet& p, const PhysicsParams& physics) {
  const int v = physics.dim - 1;
  const double g = -physics.gravity[v];
  for (int k = 0; k < 3; ++k)
    if (k != v && physics.gravity[k] != 0)
      throw std::invalid_argument("a hydrostatic start needs gravity along the vertical axis");
  if (g <= 0) throw std::invalid_argument("a hydrostatic start needs gravity pointing down");
  const double l0 = physics.l0;
  const double kappa =
      vertical_compression_stiffness(physics.dim, physics.re_density, physics.scheme);
  const double strain_per_depth = g / (physics.sound_speed * physics.sound_speed * kappa);

  // Columns by horizontal lattice position (the lattice offset cancels in the rounding
  // against the first fluid particle).
  std::map<std::pair<long, long>, std::vector<std::size_t>> columns;
  bool first = true;
  double x0 = 0, y0 = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    const double x = p.position[i].x, y = physics.dim == 3 ? double(p.position[i].y) : 0.0;
    if (first) x0 = x, y0 = y, first = false;
    columns[{std::lround((x - x0) / l0), std::lround((y - y0) / l0)}].push_back(i);
  }
  for (auto& [key, members] : columns) {
    std::sort(members.begin(), members.end(), [&](std::size_t a, std::size_t b) {
      return coordinate(p.position[a], v) < coordinate(p.position[b], v);
    });
    const std::size_t n = members.size();
    const auto depth = [&](std::size_t k) {  // k counted from the bottom
      return (double(n - 1 - k) + 0.5) * l0;
    };
    const auto strain = [&](std::size_t k) { return strain_per_depth * depth(k); };
    std::vector<double> height(n);
    for (std::size_t k = 0; k < n; ++k) height[k] = coordinate(p.position[members[k]], v);
    double shift = 0.5 * strain(0) * l0;  // how far particle k moves down
    for (std::size_t k = 0; k < n; ++k) {
      // The gap below k shrinks by the mean strain of its two ends.
      if (k > 0) shift += 0.5 * (strain(k - 1) + strain(k)) * (height[k] - height[k - 1]);
      set_coordinate(p.position[members[k]], v, height[k] - shift);
      // The continuity density model's state: rho g h = c^2 rho0 e.
      p.compression[members[k]] = real(g * depth(k) / (physics.sound_speed * physics.sound_speed));
    }
  }
}

}  // namespace mps

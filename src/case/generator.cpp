#include "case/generator.hpp"

#include <algorithm>

namespace mps {
namespace {

double product(const Index3& n) {
  return static_cast<double>(n[0]) * static_cast<double>(n[1]) * static_cast<double>(n[2]);
}

Index3 solid_box_points(const TankLattice& t) {
  Index3 n{};
  for (int k = 0; k < 3; ++k) n[k] = t.solid_below[k] + t.interior[k] + t.solid_above[k];
  return n;
}

// Lattice steps from the interior: 0 inside, 1 for the layer touching the fluid.
long layer_of(const TankLattice& t, const Index3& i) {
  long layer = 0;
  for (int k = 0; k < 3; ++k) {
    if (i[k] < 0) layer = std::max(layer, -i[k]);
    if (i[k] >= t.interior[k]) layer = std::max(layer, i[k] - t.interior[k] + 1);
  }
  return layer;
}

Vec3 position_of(const TankLattice& t, const Index3& i) {
  return {static_cast<real>(static_cast<double>(i[0]) * t.l0),
          static_cast<real>(static_cast<double>(i[1]) * t.l0),
          static_cast<real>(static_cast<double>(i[2]) * t.l0)};
}

// Calls visit(index) for every point of the inclusive box first..last, x fastest.
template <class Visit>
void for_each_point(const Index3& first, const Index3& last, Visit visit) {
  for (long z = first[2]; z <= last[2]; ++z) {
    for (long y = first[1]; y <= last[1]; ++y) {
      for (long x = first[0]; x <= last[0]; ++x) visit(Index3{x, y, z});
    }
  }
}

}  // namespace

ParticleCounts count_particles(const TankLattice& t) {
  Index3 fluid{};
  for (int k = 0; k < 3; ++k) fluid[k] = std::max(0L, t.fluid_last[k] - t.fluid_first[k] + 1);
  return {product(fluid), product(solid_box_points(t)) - product(t.interior)};
}

Bounds particle_bounds(const TankLattice& t) {
  Bounds b;
  for (int k = 0; k < 3; ++k) {
    b.min[k] = static_cast<double>(-t.solid_below[k]) * t.l0;
    b.max[k] = static_cast<double>(t.interior[k] - 1 + t.solid_above[k]) * t.l0;
  }
  return b;
}

ParticleSet generate_particles(const TankLattice& t) {
  ParticleSet set;
  const ParticleCounts counts = count_particles(t);
  const auto n = static_cast<std::size_t>(counts.total());
  set.reserve(n);
  for_each_point(t.fluid_first, t.fluid_last,
                 [&](const Index3& i) { set.add(position_of(t, i), t.fluid_velocity, kFluid); });
  Index3 first{}, last{};
  for (int k = 0; k < 3; ++k) {
    first[k] = -t.solid_below[k];
    last[k] = t.interior[k] - 1 + t.solid_above[k];
  }
  for_each_point(first, last, [&](const Index3& i) {
    const long layer = layer_of(t, i);
    if (layer == 0) return;
    set.add(position_of(t, i), Vec3{}, layer <= t.wall_layers ? kWall : kDummy);
  });
  return set;
}

}  // namespace mps

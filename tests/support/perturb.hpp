// Fluid particles moved off their lattice by a seeded random amount: a disordered start
// (particle shifting), or an ensemble of starts that differ only at the rounding's scale.
#pragma once

#include <random>

#include "mps/case.hpp"

namespace mps {

// Each fluid particle moved by up to `amplitude` l0 along each of the case's axes.
inline void perturb(Case& c, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude * c.physics.l0, amplitude * c.physics.l0);
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    if (c.particles.type[i] != kFluid) continue;
    Vec3& r = c.particles.position[i];
    r.x += real(u(rng));
    r.y += real(u(rng));
    if (c.physics.dim == 3) r.z += real(u(rng));
  }
}

}  // namespace mps

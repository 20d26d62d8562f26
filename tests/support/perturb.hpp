// Fluid particles moved off their lattice by a seeded random amount: a disordered start
// (particle shifting), or an ensemble of starts that differ only at the rounding's scale.
// The case key [particles] jitter does the same (src/case/fluid_jitter.hpp).
#pragma once

#include "case/fluid_jitter.hpp"
#include "mps/case.hpp"

namespace mps {

// Each fluid particle moved by up to `amplitude` l0 along each of the case's axes.
inline void perturb(Case& c, double amplitude, unsigned seed) {
  jitter_fluid(c.particles, c.physics.l0, c.physics.dim, amplitude, seed);
}

}  // namespace mps

// A start off the lattice ([particles] jitter, jitter_seed): the fluid particles moved
// by a seeded random amount. A violent flow is chaotic, so one run's figure (a wall
// pressure, a front) is one sample; starts that differ at the rounding's scale make an
// ensemble whose spread is that figure's uncertainty (and a larger jitter a disordered
// start).
#pragma once

#include "mps/particles.hpp"

namespace mps {

// Moves each fluid particle of p by a uniform amount in [-amplitude l0, amplitude l0]
// along each of the dim axes; the others stay. The sequence is mt19937(seed)'s, drawn
// particle by particle, x then y (then z): the same start on every rank and machine.
void jitter_fluid(ParticleSet& p, double l0, int dim, double amplitude, unsigned seed);

}  // namespace mps

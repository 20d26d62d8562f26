// The hydrostatic start ([particles] initial_pressure = "hydrostatic"): fluid generated
// on the lattice has n = n0 everywhere, so it starts with zero pressure and falls until
// the pressure builds up (an acoustic time H / c, ringing after). Water at rest in an
// experiment carries rho g h; compressing each vertical column of fluid so that the
// equation of state gives it starts the run there.
#pragma once

#include "mps/params.hpp"
#include "mps/particles.hpp"

namespace mps {

// Moves the fluid particles of p down within their vertical lattice column (particles
// within l0 / 2 of one another horizontally): the spacing below a particle at depth h
// shrinks by the strain eps(h) = g h / (c^2 kappa), kappa the lattice's
// d(n / n0) / d(eps) (vertical_compression_stiffness), so that
// P = rho c^2 (n / n0 - 1) = rho g h to first order in g h / c^2. The depth is the
// weight of the column's water above: h = (particles above + 1/2) l0. The column's
// lowest particle moves down by half its own strain (the solid below does not
// compress). Gravity must point down the vertical axis (dim - 1); throws
// std::invalid_argument otherwise.
void compress_to_hydrostatic(ParticleSet& p, const PhysicsParams& physics);

}  // namespace mps

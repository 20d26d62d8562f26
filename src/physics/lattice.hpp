// Proc 0: n0 and lambda0 from a perfect lattice around a fully surrounded particle.
#pragma once

#include "mps/params.hpp"
#include "physics/pair_terms.hpp"

namespace mps {

struct LatticeSums {
  double n0 = 0;                 // sum_j w(r_j)
  double lambda0_over_l0sq = 0;  // sum_j r_j^2 w / sum_j w, in units of l0^2
  int neighbours = 0;            // lattice points with 0 < r < re
};

enum class WeightRole { kDensity, kGradient, kLaplacian };

// Sums over the square (2D) or cubic (3D) lattice of unit spacing, radius re_over_l0.
LatticeSums lattice_sums(int dim, double re_over_l0, Scheme scheme, WeightRole role);

// d(n / n0) / d(eps) at eps = 0 for the lattice compressed by (1 - eps) along the
// vertical axis only (the density weight at re_over_l0): how much a uniaxial strain
// raises the number density, and so the pressure (hydrostatic start, case_loader).
double vertical_compression_stiffness(int dim, double re_over_l0, Scheme scheme);

// Radii, n0 per radius, lambda0 and material constants, in the solver's real type.
StageConstants make_stage_constants(const PhysicsParams& params);

}  // namespace mps

// Constants every stage needs, computed once per run (Proc 0: src/physics/lattice.cpp).
#pragma once

#include "mps/real.hpp"

namespace mps {

struct StageConstants {
  int dim = 3;
  real re_density = 0, re_gradient = 0, re_laplacian = 0;  // absolute [m]
  real n0_density = 0, n0_gradient = 0, n0_laplacian = 0;
  real lambda0 = 0;  // [m^2]
  real rho = 1000, nu = 0, c = 0;
  Vec3 gravity;
  bool clip_negative_pressure = true;
  bool wall_extrapolation = false;                  // WallPressure::kExtrapolated
  real restitution = 0.2f, collision_distance = 0;  // absolute [m]
  // Particle shifting (physics.shifting): C l0^2 [m^2], the largest shift per step [m]
  // and the number density below which a particle is on the free surface.
  real shift_diffusion = 0, shift_limit = 0, surface_density = 0;
  // The continuity density model (physics.density_model): d / n0_G of the divergence,
  // delta h c 2d / (lambda0 n0_L) of the diffusive term's Laplacian [m^2/s / m^2], and the
  // hydrostatic gradient of the compression, g / c^2 [1/m], which that term leaves alone.
  bool continuity = false;
  real divergence_scale = 0, density_diffusion = 0;
  Vec3 hydrostatic_compression;
};

}  // namespace mps

#include "physics/lattice.hpp"

#include <cmath>

namespace mps {
namespace {

// The free-surface criterion n_i < beta n0 of Koshizuka & Oka (1996), beta = 0.97.
constexpr double kSurfaceBeta = 0.97;

template <class W>
double weight(WeightRole role, double r, double re) {
  switch (role) {
    case WeightRole::kDensity:
      return W::density(r, re);
    case WeightRole::kGradient:
      return W::gradient(r, re);
    case WeightRole::kLaplacian:
      return W::laplacian(r, re);
  }
  return 0;
}

// vertical_scale: the lattice's spacing along the vertical axis (dim - 1), in l0.
template <class W>
LatticeSums sum_lattice(int dim, double re, WeightRole role, double vertical_scale = 1) {
  LatticeSums s;
  const int reach = static_cast<int>(std::ceil(re));
  const int kz = dim == 3 ? reach : 0;
  double r2w = 0;
  for (int i = -reach; i <= reach; ++i)
    for (int j = -reach; j <= reach; ++j)
      for (int k = -kz; k <= kz; ++k) {
        const double v = (dim == 3 ? k : j) * vertical_scale;
        const double h2 = dim == 3 ? double(i * i + j * j) : double(i * i);
        const double r = std::sqrt(h2 + v * v);
        if (r == 0 || r >= re) continue;
        const double w = weight<W>(role, r, re);
        s.n0 += w;
        r2w += r * r * w;
        ++s.neighbours;
      }
  s.lambda0_over_l0sq = r2w / s.n0;
  return s;
}

}  // namespace

LatticeSums lattice_sums(int dim, double re_over_l0, Scheme scheme, WeightRole role) {
  return scheme == Scheme::kPFlow ? sum_lattice<PFlowWeights>(dim, re_over_l0, role)
                                  : sum_lattice<TextbookWeights>(dim, re_over_l0, role);
}

double vertical_compression_stiffness(int dim, double re_over_l0, Scheme scheme) {
  // Central difference; the reach of ceil(re) lattice points covers the stretched side.
  const double e = 1e-5;
  const auto n = [&](double scale) {
    return scheme == Scheme::kPFlow
               ? sum_lattice<PFlowWeights>(dim, re_over_l0, WeightRole::kDensity, scale).n0
               : sum_lattice<TextbookWeights>(dim, re_over_l0, WeightRole::kDensity, scale).n0;
  };
  return (n(1 - e) - n(1 + e)) / (2 * e * n(1));
}

StageConstants make_stage_constants(const PhysicsParams& p) {
  StageConstants k;
  const double l0 = p.l0;
  k.dim = p.dim;
  k.re_density = real(p.re_density * l0);
  k.re_gradient = real(p.re_gradient * l0);
  k.re_laplacian = real(p.re_laplacian * l0);
  k.n0_density = real(lattice_sums(p.dim, p.re_density, p.scheme, WeightRole::kDensity).n0);
  k.n0_gradient = real(lattice_sums(p.dim, p.re_gradient, p.scheme, WeightRole::kGradient).n0);
  const LatticeSums lap = lattice_sums(p.dim, p.re_laplacian, p.scheme, WeightRole::kLaplacian);
  k.n0_laplacian = real(lap.n0);
  k.lambda0 = real(lap.lambda0_over_l0sq * l0 * l0);
  k.rho = real(p.rho);
  k.nu = real(p.nu);
  k.c = real(p.sound_speed);
  k.gravity = {real(p.gravity[0]), real(p.gravity[1]), real(p.gravity[2])};
  k.clip_negative_pressure = p.clip_negative_pressure;
  k.wall_extrapolation = p.wall_pressure == WallPressure::kExtrapolated;
  k.restitution = real(p.restitution);
  k.collision_distance = real(p.collision_distance * l0);
  k.shift_diffusion = real(p.shifting_coefficient * l0 * l0);
  k.shift_limit = real(p.shifting_limit * l0);
  k.surface_density = real(kSurfaceBeta * k.n0_density);
  k.continuity = p.density_model == DensityModel::kContinuity;
  k.divergence_scale = real(p.dim / double(k.n0_gradient));
  // h = re / 2: the support radius of an SPH kernel is 2h (delta-SPH's delta h c).
  const double h = 0.5 * p.re_laplacian * l0;
  k.density_diffusion = real(p.density_diffusion * h * p.sound_speed * 2 * p.dim /
                             (double(k.lambda0) * double(k.n0_laplacian)));
  const double c2 = p.sound_speed * p.sound_speed;
  k.hydrostatic_compression = {real(p.gravity[0] / c2), real(p.gravity[1] / c2),
                               real(p.gravity[2] / c2)};
  return k;
}

}  // namespace mps

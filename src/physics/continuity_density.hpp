// The continuity density model (physics.density_model = "continuity", docs/physics.md
// section 12): the fluid's compression e = rho / rho0 - 1 evolves by the continuity
// equation with delta-SPH's diffusive term (Molteni & Colagrossi 2009, with the
// hydrostatic part left out as Fourtakas et al. 2019 do), in MPS operators:
//   de_i/dt = -(1 + e_i) (div u)_i + delta h c (lap e')_i,   P_i = c^2 rho0 e_i,
//   (div u)_i = (d / n0_G) sum_j (u_j - u_i) . r_ij w_G(r) / r^2   over every active j,
//   (lap e')_i = (2d / (lambda0 n0_L)) sum_j (e_j - e_i - g . r_ij / c^2) w_L(r)   fluid j.
// The number density still comes from the positions (the free surface, the shift, the
// walls' pressure). Why: at the sound speeds that keep the flow weakly compressible, the
// number density of a disordered neighbourhood scatters by more than the compression
// that carries the load, so its pressure is noise (physics.md, "Open questions"); the
// compression integrates the flow's divergence instead, and the diffusive term damps
// its particle-scale noise.
#pragma once

#include "physics/pair_terms.hpp"

namespace mps {

// The pass's three sums: the number density, the divergence's and the Laplacian's.
struct ContinuityAcc {
  real density = 0, divergence = 0, diffusion = 0;
};
MPS_HD void combine(ContinuityAcc& a, ContinuityAcc b) {
  a.density += b.density;
  a.divergence += b.divergence;
  a.diffusion += b.diffusion;
}

// The compression's rate of change from the pass's sums (e_i the compression at the
// step's begin; the velocities and positions the predicted ones).
MPS_HD real compression_rate(real e, const ContinuityAcc& acc, const StageConstants& k) {
  return -(real(1) + e) * k.divergence_scale * acc.divergence + k.density_diffusion * acc.diffusion;
}

// The equation of state of the compression, clipped at zero where asked.
MPS_HD real pressure_from_compression(real e, const StageConstants& k) {
  const real p = k.c * k.c * k.rho * e;
  return (k.clip_negative_pressure && p < real(0)) ? real(0) : p;
}

// The density stage of the model: the number density as NumberDensityTerm's, and for
// fluid particles the compression's rate, left in `pressure` for advance_compression
// (the compression of a neighbour must stay the step's begin value while the pass runs).
// Walls and dummies take their pressures as in the number density model.
template <class W>
struct ContinuityDensityTerm {
  ParticleView p;
  StageConstants k;
  const double* dt;  // the step's (0 for the output's pass), on the pass's side
  struct Self {
    Vec3 r, u;
    real e, half_dt;
    std::int8_t type;
  };
  struct Other {
    Vec3 r, u;
    real e;
    std::int8_t type;
    bool fluid;  // fluid, or a fluid particle's copy in this rank's halo
  };
  using Acc = ContinuityAcc;

  MPS_HD bool applies(int i) const { return is_active(p.type[i]); }
  MPS_HD Self self(int i) const {
    return {p.pos[i], p.vel[i], p.compression[i], real(0.5 * *dt), p.type[i]};
  }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, p.vel[j], p.compression[j], q.type, is_fluid(q.type) || p.body[j] == kFluidCopy};
  }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = o.r - s.r;
    const real r2 = norm2(d);
    acc.density += density_pair<W>(r2, is_active(o.type), k.re_density);
    if (!is_fluid(s.type) || !is_active(o.type)) return;
    // The divergence at the predictor's mid-step (r* - dt u*/2): the pair's term is the
    // rate of change of a function of its distance, whose second derivative, taken at
    // the step's end, would add a compression of order (dt du)^2 every step (see below).
    const Vec3 du = o.u - s.u;
    const Vec3 dm = d - s.half_dt * du;
    const real rm2 = norm2(dm);
    if (pair_within(rm2, k.re_gradient))
      acc.divergence += dot(du, dm) * gradient_weight<W>(rm2, k.re_gradient);
    if (o.fluid && pair_within(r2, k.re_laplacian))
      acc.diffusion += (o.e - s.e - dot(k.hydrostatic_compression, d)) *
                       W::laplacian(distance_of(r2), k.re_laplacian);
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    p.number_density[i] = acc.density;
    if (is_fluid(s.type))
      p.pressure[i] = compression_rate(s.e, acc, k);
    else
      p.pressure[i] = s.type == kDummy ? real(0) : pressure_from_density(acc.density, k);
  }
};

// After ContinuityDensityTerm: e += dt de/dt and the fluid's pressure from it (dt = 0
// gives the pressure of the current compression: the output's fields).
MPS_HD void advance_compression(const ParticleView& p, int i, real dt, const StageConstants& k) {
  if (!is_fluid(p.type[i])) return;
  const real e = p.compression[i] + dt * p.pressure[i];
  p.compression[i] = e;
  p.pressure[i] = pressure_from_compression(e, k);
}

}  // namespace mps

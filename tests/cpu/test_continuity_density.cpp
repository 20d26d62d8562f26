// The continuity density model (physics.density_model = "continuity",
// src/physics/continuity_density.hpp) on the initial lattice of a 2D tank, against the
// continuous operators it discretises: the divergence of a linear velocity field, a
// hydrostatic compression at rest (which the diffusive term must leave alone), and the
// diffusive term's own Laplacian of one raised particle. Brute force over all pairs, no
// buckets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "mps/stage_constants.hpp"
#include "physics/continuity_density.hpp"
#include "physics/lattice.hpp"
#include "support/all_pairs.hpp"

namespace mps {
namespace {

using testing::all_pairs;

struct ContinuityTank {
  Case c;
  StageConstants k;
  double surface = 0;  // the water's top: the top particle centre + l0/2

  ContinuityTank()
      : c(load_case(MPS_SOURCE_DIR "/validation/cases/hydrostatic_2d.toml",
                    {"physics.density_model=\"continuity\""})),
        k(make_stage_constants(c.physics)) {
    const ParticleSet& p = c.particles;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == kFluid) surface = std::max(surface, double(p.position[i].y));
    surface += 0.5 * c.physics.l0;
  }
  // The compressions' rates of change, left in pressure by the pass.
  std::vector<real> rates() {
    const double at_rest = 0;  // no step: the rates at the particles' positions
    all_pairs(ContinuityDensityTerm<PFlowWeights>{host_view(c.particles), k, &at_rest},
              int(c.particles.size()));
    return c.particles.pressure;
  }
  // Fluid particles whose whole neighbourhood (within the largest radius) is on the
  // lattice: not within a radius of the free surface.
  bool interior(std::size_t i) const {
    const ParticleSet& p = c.particles;
    return p.type[i] == kFluid && double(p.position[i].y) < surface - 2.2 * c.physics.l0;
  }
};

TEST(ContinuityDensity, ConstantsFollowTheCase) {
  ContinuityTank t;
  ASSERT_TRUE(t.k.continuity);
  EXPECT_EQ(t.c.physics.density_model, DensityModel::kContinuity);
  EXPECT_DOUBLE_EQ(t.c.physics.density_diffusion, 0.1);  // Marrone et al. (2011)'s delta
  EXPECT_NEAR(t.k.hydrostatic_compression.y, -9.81 / (15.0 * 15.0), 1e-9);
  // The equation of state of the compression: P = c^2 rho0 e, clipped at 0.
  EXPECT_NEAR(pressure_from_compression(real(1e-3), t.k), 225.0, 1e-3);
  EXPECT_EQ(pressure_from_compression(real(-1e-3), t.k), real(0));
}

// u = A r: div u = tr A, so de/dt = -(1 + e) tr A at every interior particle, whatever
// the off-diagonal part (a shear or a rotation has no divergence).
TEST(ContinuityDensity, DivergenceOfALinearVelocityFieldIsItsTrace) {
  ContinuityTank t;
  ParticleSet& p = t.c.particles;
  const double axx = 0.7, axy = 0.4, ayx = -0.9, ayy = -0.2, e0 = 2e-3;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 r = p.position[i];
    p.velocity[i] = {real(axx * r.x + axy * r.y), real(ayx * r.x + ayy * r.y), 0};
    p.compression[i] = real(e0);
  }
  // A uniform compression is not the diffusive term's rest state (the hydrostatic one
  // is), and beside the floor its one-sided neighbourhood would see the difference.
  t.k.hydrostatic_compression = {};
  const std::vector<real> rate = t.rates();
  const double expected = -(1 + e0) * (axx + ayy);
  int checked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!t.interior(i)) continue;
    EXPECT_NEAR(rate[i], expected, 1e-4 * std::abs(expected))
        << "particle " << i << " at " << p.position[i].x << ", " << p.position[i].y;
    ++checked;
  }
  EXPECT_GT(checked, 500);
}

// Water at rest with e = g (H - y) / c^2, the equation of state's rho g h: nothing moves
// and the diffusive term's hydrostatic part cancels pair by pair, so every fluid particle
// keeps its compression, at the free surface too. Without that part (delta-SPH's
// original term) the surface's one-sided neighbourhood diffuses it.
TEST(ContinuityDensity, HydrostaticCompressionAtRestStays) {
  ContinuityTank t;
  ParticleSet& p = t.c.particles;
  const double c2 = 15.0 * 15.0, g = 9.81;
  for (std::size_t i = 0; i < p.size(); ++i)
    p.compression[i] = p.type[i] == kFluid ? real(g * (t.surface - p.position[i].y) / c2) : 0;
  const std::vector<real> rate = t.rates();
  t.k.hydrostatic_compression = {};  // the uncorrected term, for scale
  const std::vector<real> uncorrected = t.rates();
  double worst = 0, top_uncorrected = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    worst = std::max(worst, std::abs(double(rate[i])));
    top_uncorrected = std::max(top_uncorrected, std::abs(double(uncorrected[i])));
  }
  // the rate of the rho g l0 a layer carries, per acoustic time l0 / c
  const double scale = g * t.c.physics.l0 / c2 / (t.c.physics.l0 / 15.0);
  EXPECT_LT(worst, 1e-4 * scale);
  EXPECT_GT(top_uncorrected, 0.05 * scale);
}

// One raised interior particle, nothing moving: the diffusive term is delta h c times the
// MPS Laplacian, -delta h c (2d / lambda0) e at the particle (its neighbours' weights sum
// to n0_L), shared out to its neighbours so that the fluid's total is kept.
TEST(ContinuityDensity, DiffusionOfARaisedParticleIsItsLaplacian) {
  ContinuityTank t;
  ParticleSet& p = t.c.particles;
  t.k.hydrostatic_compression = {};
  std::size_t raised = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (t.interior(i) && std::abs(p.position[i].x - 0.05) < 0.003 &&
        std::abs(p.position[i].y - 0.1) < 0.003)
      raised = i;  // in the middle of the water: every neighbour is fluid
  ASSERT_TRUE(t.interior(raised));
  const double e = 1e-3;
  p.compression[raised] = real(e);
  const std::vector<real> rate = t.rates();
  const double delta = 0.1, h = 0.5 * 2.1 * t.c.physics.l0, c = 15.0, dim = 2;
  const double expected = -delta * h * c * 2 * dim / double(t.k.lambda0) * e;
  EXPECT_NEAR(rate[raised], expected, 1e-4 * std::abs(expected));
  double total = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) total += rate[i];
  EXPECT_NEAR(total, 0.0, 1e-5 * std::abs(expected));
}

// advance_compression: e += dt de/dt, then the pressure of the new compression; dt = 0
// (the output's pass) keeps the state.
TEST(ContinuityDensity, AdvanceIntegratesTheRate) {
  ContinuityTank t;
  ParticleSet& p = t.c.particles;
  std::size_t i = 0;
  while (p.type[i] != kFluid) ++i;
  p.compression[i] = real(1e-3);
  p.pressure[i] = real(0.5);  // the rate [1/s]
  advance_compression(host_view(p), int(i), real(2e-3), t.k);
  EXPECT_NEAR(p.compression[i], 2e-3, 1e-9);
  EXPECT_NEAR(p.pressure[i], 15.0 * 15.0 * 1000.0 * 2e-3, 1e-3);
  p.pressure[i] = real(7);
  advance_compression(host_view(p), int(i), real(0), t.k);
  EXPECT_NEAR(p.compression[i], 2e-3, 1e-9);
}

// A pair's divergence term is the rate of change of a function of its distance alone,
// (u_j - u_i) . r_ij w(r) / r^2 = dF(r)/dt with F' = w(r) / r, so when every particle
// comes back to where it started the exact integral of -div u is zero. A shear that
// oscillates about the lattice (div u = 0, but every pair off the axes closes and opens)
// is integrated here as the solver does: the rate at the predicted positions r* and
// velocities u* (r* = r + dt u*), then e += dt de/dt. Taken at r*, the step's end, the
// rate of g(t) = F(|r_ij(t)|) is off its step's mean by g'' dt / 2, with
// g'' = F'' rdot^2 + F' (|u_ij|^2 - rdot^2) / r (the pair's radial acceleration on a
// straight path): a compression that only grows (isotropic noise: the F'' part wins, e
// grows) or only falls (this shear: the second). Taken at the step's middle, r* - dt u*
// / 2, it is the mean to that order.
struct ShearCycle {
  double left = 0;       // the compression of a particle in the middle after the cycles
  double predicted = 0;  // -(d / n0_G) g'' dt^2 / 2, summed over its steps and pairs
};
ShearCycle oscillating_shear(int steps, int periods, bool rate_at_step_end) {
  ContinuityTank t;
  ParticleSet& p = t.c.particles;
  t.k.hydrostatic_compression = {};
  t.k.density_diffusion = 0;  // the divergence alone
  const std::vector<Vec3> start = p.position;
  std::size_t centre = 0;  // the fluid particle nearest (0.05, 0.1), mid-water
  for (std::size_t i = 0; i < p.size(); ++i)
    if (std::hypot(start[i].x - 0.05, start[i].y - 0.1) <
        std::hypot(start[centre].x - 0.05, start[centre].y - 0.1))
      centre = i;
  const double pi = std::acos(-1.0), amplitude = 0.2, dt = 1.0 / steps;
  const double yc = start[centre].y, re = 2.1 * t.c.physics.l0;
  const auto shear = [&](int step) { return amplitude * std::sin(2 * pi * step / steps); };
  const double at_end = 0, *pass_dt = rate_at_step_end ? &at_end : &dt;
  ShearCycle out;
  for (int n = 0; n < steps * periods; ++n) {
    const double rate = (shear(n + 1) - shear(n)) / dt;  // the step's shear rate
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double y = double(start[i].y) - yc;
      p.position[i].x = real(double(start[i].x) + shear(n + 1) * y);
      p.velocity[i] = {real(rate * y), 0, 0};
    }
    for (std::size_t j = 0; j < p.size(); ++j) {  // w = re / r - r / re
      const double dx = double(p.position[j].x) - double(p.position[centre].x);
      const double dy = double(p.position[j].y) - double(p.position[centre].y);
      const double r = std::hypot(dx, dy), u = rate * (double(start[j].y) - yc);
      if (j == centre || r >= re) continue;
      const double rdot = u * dx / r, f1 = re / (r * r) - 1 / re, f2 = -2 * re / (r * r * r);
      const double g2 = f2 * rdot * rdot + f1 * (u * u - rdot * rdot) / r;
      out.predicted -= double(t.k.divergence_scale) * g2 * dt * dt / 2;
    }
    all_pairs(ContinuityDensityTerm<PFlowWeights>{host_view(p), t.k, pass_dt}, int(p.size()));
    for (std::size_t i = 0; i < p.size(); ++i)
      advance_compression(host_view(p), int(i), real(dt), t.k);
  }
  out.left = p.compression[centre];
  return out;
}

TEST(ContinuityDensity, CompressionReturnsWhenTheParticlesDo) {
  const ShearCycle end40 = oscillating_shear(40, 2, true), end80 = oscillating_shear(80, 2, true);
  const ShearCycle mid40 = oscillating_shear(40, 2, false);
  std::printf(
      "compression left after two cycles: at the step's end %.3e (40 steps a cycle, "
      "predicted %.3e), %.3e (80, predicted %.3e); mid-step %.3e (40)\n",
      end40.left, end40.predicted, end80.left, end80.predicted, mid40.left);
  // the step's-end rate: the drift the expansion predicts, first order in dt
  EXPECT_NEAR(end40.left, end40.predicted, 0.05 * std::abs(end40.predicted));
  EXPECT_NEAR(end80.left, end80.predicted, 0.05 * std::abs(end80.predicted));
  EXPECT_NEAR(end40.left / end80.left, 2.0, 0.2);
  // the solver's mid-step rate: less than a hundredth of it
  EXPECT_LT(std::abs(mid40.left), 0.01 * std::abs(end40.left));
}

TEST(ContinuityDensity, CaseKeys) {
  const std::string file = std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml";
  EXPECT_EQ(load_case(file).physics.density_model, DensityModel::kNumberDensity);
  const Case c =
      load_case(file, {"physics.density_model=\"continuity\"", "physics.density_diffusion=0.2"});
  EXPECT_EQ(c.physics.density_model, DensityModel::kContinuity);
  EXPECT_DOUBLE_EQ(c.physics.density_diffusion, 0.2);
  EXPECT_THROW(load_case(file, {"physics.density_model=\"sph\""}), CaseError);
  EXPECT_THROW(load_case(file, {"physics.density_diffusion=-0.1"}), CaseError);
  // the P1 case sets the model with the minimum form and the extrapolated wall pressure
  const Case p1 = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak2d_pressure.toml",
                            {"particles.spacing=0.04"});
  EXPECT_EQ(p1.physics.density_model, DensityModel::kContinuity);
  EXPECT_EQ(p1.physics.gradient_form, GradientForm::kMinimum);
  EXPECT_EQ(p1.physics.wall_pressure, WallPressure::kExtrapolated);
}

}  // namespace
}  // namespace mps

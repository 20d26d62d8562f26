// The pressure options on the initial lattice of a 2D tank holding the exact hydrostatic
// field. physics.wall_pressure = "extrapolated" (src/physics/wall_pressure.hpp): the walls
// and dummies take the field's continuation and the bottom fluid layer is in balance with
// gravity; with the default wall pressure it is not. output.pressure = "smoothed"
// (src/physics/smoothed_pressure.hpp): the field is kept and noise on it is reduced as the
// kernel's weights predict.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "mps/stage_constants.hpp"
#include "physics/lattice.hpp"
#include "physics/smoothed_pressure.hpp"
#include "physics/wall_pressure.hpp"
#include "support/all_pairs.hpp"

namespace mps {
namespace {

using testing::all_pairs;

struct Tank {
  Case c;
  StageConstants k;
  std::vector<Vec3> accel;
  std::vector<real> min_pressure;
  double surface = 0, rho_g = 0;

  explicit Tank(const std::string& wall_pressure)
      : c(load_case(MPS_SOURCE_DIR "/validation/cases/hydrostatic_2d.toml",
                    {"physics.wall_pressure=\"" + wall_pressure + "\""})),
        k(make_stage_constants(c.physics)),
        accel(c.particles.size()),
        min_pressure(c.particles.size()) {
    ParticleSet& p = c.particles;
    rho_g = c.physics.rho * -c.physics.gravity[1];
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == kFluid) surface = std::max(surface, double(p.position[i].y));
    surface += 0.5 * c.physics.l0;
    for (std::size_t i = 0; i < p.size(); ++i)
      p.pressure[i] = p.type[i] == kFluid ? real(hydrostatic(p.position[i])) : real(0);
  }
  double hydrostatic(Vec3 r) const { return rho_g * (surface - double(r.y)); }
  // Whether a fluid particle is within the extrapolation's radius of particle i.
  bool fluid_within_reach(std::size_t i) const {
    const ParticleSet& p = c.particles;
    const real re2 = real(k.re_gradient * k.re_gradient);
    for (std::size_t j = 0; j < p.size(); ++j)
      if (p.type[j] == kFluid && norm2(p.position[j] - p.position[i]) < re2) return true;
    return false;
  }
  ParticleView view() {
    ParticleSet& p = c.particles;
    ParticleView v;
    v.pos = p.position.data();
    v.vel = p.velocity.data();
    v.accel = accel.data();
    v.pressure = p.pressure.data();
    v.number_density = p.number_density.data();
    v.min_pressure = min_pressure.data();
    v.type = p.type.data();
    v.body = p.body.data();
    v.n = int(p.size());
    return v;
  }
  // The fluid particle on the floor in the middle of the tank.
  std::size_t bottom_centre() const {
    const ParticleSet& p = c.particles;
    std::size_t best = 0;
    double best_d = 1e30;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != kFluid) continue;
      const double d = std::abs(p.position[i].x - 0.05) + std::abs(p.position[i].y);
      if (d < best_d) best_d = d, best = i;
    }
    return best;
  }
};

TEST(WallPressure, ExtrapolationContinuesTheHydrostaticField) {
  Tank t("extrapolated");
  ASSERT_TRUE(t.k.wall_extrapolation);
  const ParticleView v = t.view();
  all_pairs(WallPressureTerm<PFlowWeights>{v, t.k}, v.n);
  const ParticleSet& p = t.c.particles;
  int checked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] == kFluid) continue;
    const bool near_fluid = t.fluid_within_reach(i);
    // a linear field is continued exactly, whatever the weights; clipped at 0 above the
    // surface (physics.clip_negative_pressure); no fluid in reach: 0
    const double expected = near_fluid ? std::max(0.0, t.hydrostatic(p.position[i])) : 0.0;
    EXPECT_NEAR(p.pressure[i], expected, 1e-4 * t.rho_g * t.surface) << "solid particle " << i;
    checked += near_fluid;
  }
  EXPECT_GT(checked, 100);
}

// A tank that accelerates by a imposes -grad P = rho (a - g) on the fluid beside its
// walls: the extrapolation continues the linear field P = rho (g - a) . (r - r_s) into
// them exactly (Adami, Hu & Adams 2012, eq. 27), clipped at 0 above the surface.
TEST(WallPressure, ExtrapolationContinuesTheFieldOfAnAcceleratingWall) {
  Tank t("extrapolated");
  ParticleSet& p = t.c.particles;
  const Vec3 a = {2.5, -1.0, 0};  // [m/s^2]
  const double rho = t.c.physics.rho, g = t.c.physics.gravity[1];
  const auto field = [&](Vec3 r) {  // zero at the surface's height over x = 0
    return rho * (-a.x * double(r.x) + (g - a.y) * (double(r.y) - t.surface));
  };
  for (std::size_t i = 0; i < p.size(); ++i)
    p.pressure[i] = p.type[i] == kFluid ? real(field(p.position[i])) : real(0);
  RigidSteps moving;
  moving.count = 1;
  moving.body[0].body = 0;  // the tank
  moving.body[0].acceleration = a;
  const ParticleView v = t.view();
  all_pairs(WallPressureTerm<PFlowWeights>{{v, t.k}, &moving}, v.n);
  int checked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] == kFluid) continue;
    const bool near_fluid = t.fluid_within_reach(i);
    if (!near_fluid) continue;
    EXPECT_NEAR(p.pressure[i], std::max(0.0, field(p.position[i])), 1e-4 * t.rho_g * t.surface)
        << "wall particle " << i;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// -grad P / rho + g = 0 on the lattice for the bottom fluid particle: exact with the
// extrapolated walls (the dummies complete its neighbourhood); far from it with the
// walls' own pressure (zero on the lattice, where n = n0) and no dummies in the gradient:
// the fluid must first compress the wall region, and settles lower.
TEST(WallPressure, BottomLayerBalancesGravityOnTheLattice) {
  for (const std::string option : {"extrapolated", "density"}) {
    Tank t(option);
    const ParticleView v = t.view();
    if (t.k.wall_extrapolation) all_pairs(WallPressureTerm<PFlowWeights>{v, t.k}, v.n);
    all_pairs(PFlowGradientTerm{v, t.k}, v.n);
    const std::size_t i = t.bottom_centre();
    const double balance = (t.accel[i].y + t.k.gravity.y) / -t.k.gravity.y;
    std::cout << option << ": bottom particle (-grad P / rho + g) / g = " << balance << "\n";
    if (option == "extrapolated")
      EXPECT_NEAR(balance, 0.0, 1e-4);
    else
      EXPECT_GT(std::abs(balance), 0.05);  // why the bottom layer sat 9-13 % low
  }
}

// A linear field is kept wherever the neighbourhood is symmetric; independent noise of
// standard deviation s on every P_j leaves s sqrt(sum w^2) / sum w on the mean.
TEST(SmoothedPressure, KeepsTheFieldAndReducesNoiseAsTheWeightsPredict) {
  Tank t("density");
  ParticleSet& p = t.c.particles;
  const double l0 = t.c.physics.l0, re = t.k.re_density, noise = 0.01 * t.rho_g * t.surface;
  std::mt19937 rng(14);
  std::normal_distribution<double> normal(0.0, noise);
  std::vector<double> exact(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    exact[i] = p.pressure[i];
    if (p.type[i] == kFluid) p.pressure[i] = real(exact[i] + normal(rng));
  }
  const ParticleView v = t.view();
  all_pairs(SmoothedPressureTerm<PFlowWeights>{v, t.k}, v.n);
  // interior: a full neighbourhood of fluid, 3 l0 from the walls and the surface
  double sum2 = 0, bias = 0;
  int n = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 r = p.position[i];
    if (p.type[i] != kFluid || r.x < 3 * l0 || r.x > 0.1 - 4 * l0 || r.y < 3 * l0 ||
        r.y > t.surface - 4 * l0)
      continue;
    const double d = t.min_pressure[i] - exact[i];
    sum2 += d * d;
    bias += d;
    ++n;
  }
  ASSERT_GT(n, 300);
  double sw = 0, sw2 = 0;  // the lattice's weights
  for (int a = -3; a <= 3; ++a)
    for (int b = -3; b <= 3; ++b) {
      const double r = std::hypot(double(a), double(b)) * l0;
      if (r == 0 || r >= re) continue;
      const double w = PFlowWeights::density(r, re);
      sw += w;
      sw2 += w * w;
    }
  const double predicted = noise * std::sqrt(sw2) / sw, measured = std::sqrt(sum2 / n);
  std::cout << "smoothed noise " << measured << " Pa, predicted " << predicted << " (raw " << noise
            << ") over " << n << " particles\n";
  EXPECT_NEAR(measured, predicted, 0.1 * predicted);             // sampling error of n ~ 500: ~3 %
  EXPECT_NEAR(bias / n, 0.0, 3 * noise / std::sqrt(double(n)));  // 3 sigma at most
}

}  // namespace
}  // namespace mps

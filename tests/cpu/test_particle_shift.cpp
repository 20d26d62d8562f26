// Particle shifting (physics.shifting = "fickian", docs/physics.md section 10): it evens
// out a perturbed lattice, leaves a flat free surface where it is, never moves a particle
// by more than the limit per step, and keeps a dam break's surge front where it was.
// (Its pass against the O(N^2) oracle: NeighbourSums, test_neighbour_sums.cpp.)
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "app/surge_front.hpp"
#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "support/brute_force.hpp"
#include "support/perturb.hpp"

namespace mps {
namespace {

const std::string kDamBreak = std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml";
constexpr const char* kFickian = "physics.shifting=\"fickian\"";

// A 2D box of 20 x 20 fluid particles (l0 = 5 mm) in the dam-break tank's walls, no
// gravity, a free surface on top; a fixed small dt so that the flow hardly moves it.
Case still_box(std::vector<std::string> sets) {
  sets.insert(sets.end(), {"tank.interior=[0.1,0.15]", "fluid.size=[0.0975,0.0975]",
                           "physics.gravity=[0.0,0.0]", "time.dt=5e-6"});
  return load_case(kDamBreak, sets);
}

double fluid_top(const ParticleSet& p) {
  double top = -1e30;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) top = std::max(top, double(p.position[i].y));
  return top;
}

// Standard deviation of the number density of the fluid more than 3 l0 below the surface
// (the surface's own deficit is not irregularity), at the current positions.
double density_spread(Solver& s) {
  s.update_output_fields();
  const ParticleSet& p = s.host_particles();
  const double below = fluid_top(p) - 3 * s.params().l0;
  double sum = 0, sum2 = 0;
  int n = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid || p.position[i].y > below) continue;
    sum += p.number_density[i];
    sum2 += double(p.number_density[i]) * p.number_density[i];
    ++n;
  }
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

double spread_after(const std::vector<std::string>& sets, int steps) {
  Case c = still_box(sets);
  perturb(c, 0.15, 7);
  Solver s(c, SolverOptions{});
  const double before = density_spread(s);
  for (int k = 0; k < steps; ++k) s.step();
  return density_spread(s) / before;
}

// The pressure alone relaxes the lattice a little (the number density's excess pushes
// crowded particles apart); shifting must do clearly better.
TEST(ParticleShift, EvensOutAPerturbedLattice) {
  const int steps = 20;
  const double none = spread_after({}, steps), fickian = spread_after({kFickian}, steps);
  std::cout << "  number density spread after " << steps << " steps, relative to the start: none "
            << none << ", fickian " << fickian << "\n";
  EXPECT_GT(none, 0.7) << "the pressure alone should leave the lattice irregular";
  EXPECT_LT(fickian, 0.4) << "shifting should more than halve the spread";
  EXPECT_LT(fickian, 0.5 * none);
}

// Shifts of the current state (accel after the pass), with the density pass first: the
// free-surface test reads its number density.
const std::vector<Vec3>& shifts(Solver& s) {
  s.sort();
  s.neighbour_pass(kDensity);
  s.neighbour_pass(kShift);
  return s.host_accel();
}

TEST(ParticleShift, FlatFreeSurfaceIsNotShiftedAlongItsNormal) {
  Case c = still_box({kFickian});
  Solver s(c, SolverOptions{});
  const std::vector<Vec3>& dr = shifts(s);
  const ParticleSet& p = s.host_particles();
  const double l0 = c.physics.l0, top = fluid_top(p);
  int surface = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    const bool on_surface = p.position[i].y > top - 0.5 * l0;
    // Away from the corners, where the walls bend the surface's normal.
    const bool mid = std::abs(p.position[i].x - 0.05) < 0.03;
    if (!on_surface || !mid) continue;
    ++surface;
    ASSERT_LT(p.number_density[i], 0.97 * s.constants().n0_density) << "not on the surface";
    EXPECT_LT(std::abs(dr[i].y), 1e-6 * l0) << "particle id " << p.id[i];
  }
  EXPECT_GE(surface, 10);
  // Without the surface treatment the missing neighbours above would push the top row
  // out of the fluid: the treatment, not a vanishing gradient, keeps it still.
  const std::vector<double> inside(p.size(), 1e30);  // no particle counts as on the surface
  const std::vector<testing::V3> raw = testing::oracle_shift(p, c.physics, inside);
  double least = 1e30;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid && p.position[i].y > top - 0.5 * l0 &&
        std::abs(p.position[i].x - 0.05) < 0.03)
      least = std::min(least, raw[i][1]);
  std::cout << "  top row: the shift along the normal without the surface treatment at least "
            << least / l0 << " l0\n";
  EXPECT_GT(least, 0.01 * l0);
}

TEST(ParticleShift, TangentialShiftAlongTheSurfaceRemains) {
  Case c = still_box({kFickian});
  const double l0 = c.physics.l0;
  // Move one mid-surface particle along the surface: the shift moves it back along it.
  const double top = fluid_top(c.particles);
  std::int64_t moved = -1;
  for (std::size_t i = 0; i < c.particles.size() && moved < 0; ++i)
    if (c.particles.type[i] == kFluid && c.particles.position[i].y > top - 0.5 * l0 &&
        std::abs(c.particles.position[i].x - 0.05) < 0.5 * l0) {
      c.particles.position[i].x += real(0.3 * l0);
      moved = c.particles.id[i];
    }
  ASSERT_GE(moved, 0);
  Solver s(c, SolverOptions{});
  const std::vector<Vec3>& dr = shifts(s);
  const ParticleSet& p = s.host_particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.id[i] == moved) {
      std::cout << "  surface particle moved by 0.3 l0 along x: shift (" << dr[i].x / l0 << ", "
                << dr[i].y / l0 << ") l0\n";
      EXPECT_LT(dr[i].x, -1e-3 * l0) << "back along the surface";
    }
}

TEST(ParticleShift, NeverMoreThanTheLimitPerStep) {
  // A coefficient large enough that the limit binds.
  Case c = still_box({kFickian, "physics.shifting_coefficient=1.0", "physics.shifting_limit=0.05"});
  perturb(c, 0.2, 11);
  const double limit = 0.05 * c.physics.l0;
  Solver s(c, SolverOptions{});
  int limited = 0;
  for (int k = 0; k < 10; ++k) {
    s.step();
    // accel holds the step's shift: the shift pass's result, applied as it stands.
    const ParticleSet& p = s.host_particles();
    const std::vector<Vec3>& dr = s.host_accel();
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.type[i] != kFluid) continue;
      const double len = std::sqrt(double(norm2(dr[i])));
      ASSERT_LE(len, limit * (1 + 1e-5)) << "step " << k << " particle id " << p.id[i];
      limited += len > limit * (1 - 1e-5);
    }
  }
  EXPECT_GT(limited, 0) << "the limit never bound: the test would be vacuous";
}

// The shipped 2D dam break with shifting runs, loses no fluid, and its surge front stays
// within a few spacings of the front without shifting (T = t sqrt(2 g / a) up to 2).
double front_at_T2(const std::vector<std::string>& sets, std::size_t& fluid_left) {
  const Case c = load_case(kDamBreak, sets);
  const double a = c.column_width, time_scale = std::sqrt(2 * -c.physics.gravity[1] / a);
  Solver s(c, SolverOptions{});
  while (s.time() * time_scale < 2.0) {
    s.step();
    if (!std::isfinite(s.last_max_speed()) || s.step_count() > 20000) {
      ADD_FAILURE() << "the run broke at t = " << s.time();
      return 0;
    }
  }
  fluid_left = s.host_particles().count(kFluid);
  return (surge_front(s.host_particles(), c.physics.l0) - c.wall_face_x) / a;
}

TEST(ParticleShift, DamBreakSurgeFrontStaysSane) {
  std::size_t fluid_none = 0, fluid_shifted = 0;
  const double none = front_at_T2({}, fluid_none);
  const double shifted = front_at_T2({kFickian}, fluid_shifted);
  std::cout << "  surge front Z at T = 2: none " << none << ", fickian " << shifted << "\n";
  EXPECT_EQ(fluid_shifted, fluid_none);
  EXPECT_GT(shifted, 1.5) << "the front should have advanced";
  EXPECT_NEAR(shifted, none, 0.2) << "within 4 l0 of the unshifted front (a = 20 l0)";
}

TEST(ParticleShift, CaseKeys) {
  EXPECT_EQ(load_case(kDamBreak).physics.shifting, Shifting::kNone);
  const Case c = load_case(kDamBreak, {kFickian, "physics.shifting_coefficient=0.02"});
  EXPECT_EQ(c.physics.shifting, Shifting::kFickian);
  EXPECT_DOUBLE_EQ(c.physics.shifting_coefficient, 0.02);
  EXPECT_DOUBLE_EQ(c.physics.shifting_limit, PhysicsParams{}.shifting_limit);
  EXPECT_THROW(load_case(kDamBreak, {"physics.shifting=\"lind\""}), CaseError);
  EXPECT_THROW(load_case(kDamBreak, {"physics.shifting_limit=0"}), CaseError);
}

}  // namespace
}  // namespace mps

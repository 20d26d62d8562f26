// Moving walls on the CUDA backend against the CPU path: the sloshing tank (translation)
// and the same tank rocking about its floor (rotation), over some hundreds of steps with
// the default engines (the GPU list engine keeps its lists while the walls move, so its
// rebuild check must count their displacement).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "bench/gpu_bench.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"

namespace mps {
namespace {

class CudaMovingWalls : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  }
};

std::vector<int> index_by_id(const ParticleSet& p) {
  std::vector<int> where(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) where[p.id[i]] = int(i);
  return where;
}

// The 2D sloshing case shaken harder (A = 2 cm at f1), optionally rocking by 3 degrees
// about the middle of its floor, so that walls move a spacing in a few hundred steps.
Case shaken_tank(bool rocking) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/sloshing2d.toml");
  MotionSpec& m = c.physics.motions.at(0);
  m.amplitude = {0.02, 0, 0};
  m.stop = 1e300;
  if (rocking) {
    m.rotation_amplitude = 3 * 3.14159265358979 / 180;
    m.centre = {0.245, -0.005, 0};
  }
  return c;
}

// Largest distance between the same particle on both backends, by type [l0].
struct Differences {
  double wall = 0, fluid = 0;
};
Differences compare(const ParticleSet& pc, const ParticleSet& pg, double l0) {
  const std::vector<int> where = index_by_id(pg);
  Differences d;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    const double e = std::sqrt(double(norm2(pc.position[i] - pg.position[where[pc.id[i]]]))) / l0;
    double& worst = pc.type[i] == kFluid ? d.fluid : d.wall;
    worst = std::max(worst, e);
  }
  return d;
}

void compare_runs(bool rocking) {
  SCOPED_TRACE(rocking ? "rocking" : "sloshing");
  const Case c = shaken_tank(rocking);
  Solver cpu(c, {});
  auto gpu = make_solver(Backend::kCuda, c, {});
  const int steps = 600;
  for (int k = 0; k < steps; ++k) {
    cpu.step();
    gpu->step();
  }
  EXPECT_NEAR(cpu.time(), gpu->time(), 1e-9 * cpu.time());
  const ParticleSet& pc = cpu.host_particles();
  const ParticleSet& pg = gpu->host_particles();
  EXPECT_EQ(pc.count(kInactive), 0u);
  EXPECT_EQ(pg.count(kInactive), 0u);
  const Differences d = compare(pc, pg, c.physics.l0);
  std::cout << "  after " << steps << " steps (t = " << cpu.time() << " s, "
            << bench::gpu_sort_count(*gpu) << " GPU sorts): largest difference walls " << d.wall
            << " l0, fluid " << d.fluid << " l0\n";
  // Walls: the same rigid step in float on both (fused multiply-adds aside).
  EXPECT_LT(d.wall, 1e-4);
  // Fluid: a smooth flow, float rounding only; a tenth of a spacing.
  EXPECT_LT(d.fluid, 0.1);
  // The list engine must not have skipped rebuilds while the walls moved: its passes
  // on the current state equal a freshly sorted CPU pass.
  Case now = c;
  now.particles = pg;
  SolverOptions reference;
  reference.engine = "opt1";
  Solver fresh(now, reference);
  fresh.sort();
  gpu->neighbour_pass(kDensity);
  fresh.neighbour_pass(kDensity);
  const ParticleSet& g = gpu->host_particles();
  const ParticleSet& f = fresh.host_particles();
  const std::vector<int> where = index_by_id(g);
  double worst = 0;
  for (std::size_t i = 0; i < f.size(); ++i)
    worst = std::max(
        worst, std::abs(double(f.number_density[i]) - double(g.number_density[where[f.id[i]]])) /
                   double(fresh.constants().n0_density));
  std::cout << "  number density against a fresh CPU sort: max rel err " << worst << "\n";
  EXPECT_LT(worst, 1e-4);
}

// The extrapolated wall pressure of an accelerating tank (its walls' acceleration in
// wall_pressure.hpp): started at the motion's largest acceleration (phase 90 degrees,
// A w^2 = 1.05 m/s^2 sideways at the first mode's frequency), a few steps on both
// backends give the same wall and dummy pressures, within float rounding of rho g h.
TEST_F(CudaMovingWalls, AcceleratingTankExtrapolatesTheSameWallPressures) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/sloshing2d.toml",
                     {"physics.wall_pressure=\"extrapolated\""});
  MotionSpec& m = c.physics.motions.at(0);
  m.amplitude = {0.02, 0, 0};
  m.phase = 3.14159265358979 / 2;
  m.ramp = 0;
  Solver cpu(c, {});
  auto gpu = make_solver(Backend::kCuda, c, {});
  for (int k = 0; k < 5; ++k) {
    cpu.step();
    gpu->step();
  }
  const ParticleSet& pc = cpu.host_particles();
  const ParticleSet& pg = gpu->host_particles();
  const std::vector<int> where = index_by_id(pg);
  const double scale = c.physics.rho * 9.81 * 0.2;  // rho g h, h = 0.2 m
  double worst = 0;
  long walls = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    if (pc.type[i] == kFluid) continue;
    worst =
        std::max(worst, std::abs(double(pc.pressure[i] - pg.pressure[where[pc.id[i]]])) / scale);
    walls += pc.pressure[i] > 0;
  }
  std::cout << "  " << walls
            << " wall/dummy particles with a pressure, max |cpu - cuda| / (rho g h) " << worst
            << "\n";
  EXPECT_GT(walls, 100);
  EXPECT_LT(worst, 1e-4);
}

TEST_F(CudaMovingWalls, SloshingTankMatchesCpu) {
  compare_runs(false);
}
TEST_F(CudaMovingWalls, RockingTankMatchesCpu) {
  compare_runs(true);
}

}  // namespace
}  // namespace mps

// CUDA backend "equivalent to reference" (Ginkgo style): every engine and block size,
// each neighbour stage and whole runs, against the CPU path on the same input.
//
// Tolerance: per particle |cuda - cpu| <= kTol * max(|cpu|, kFloor * rms(cpu)), with
// kTol = 1e-4 (float sums of ~300 terms in a different order and with fused
// multiply-adds) and kFloor = 5e-2 so that sums that cancel to near zero are judged
// against the field's own scale (a pressure gradient near a wall is a sum of ~50 terms
// each some 100 times the result: the warp engine's reordered sum differs by 2e-6 rms).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "app/surge_front.hpp"
#include "bench/gpu_bench.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "solver/engine_table.hpp"
#include "support/random_particles.hpp"

namespace mps {
namespace {

constexpr double kTol = 1e-4;
constexpr double kFloor = 5e-2;

struct EngineCase {
  const char* engine;
  int block;
};

// Every GPU engine of the table at its default block size, and beside them the block sizes
// that stress a kernel's assumptions (opt2's staging chunks, warps and tiles of other sizes).
std::vector<EngineCase> engine_cases() {
  std::vector<EngineCase> cases;
  for (const EngineEntry& e : mps::kEngines)
    if (e.backend == Backend::kCuda) cases.push_back({e.name, e.default_block});
  const EngineCase other_blocks[] = {{"opt2", 16},  {"opt2", 32}, {"opt2", 128},
                                     {"warp", 256}, {"list", 64}, {"list-lanes4", 64},
                                     {"tile", 64},  {"tile", 256}};
  cases.insert(cases.end(), std::begin(other_blocks), std::end(other_blocks));
  return cases;
}
const std::vector<EngineCase> kEngineCases = engine_cases();

std::string engine_label(const EngineCase& e) {
  return std::string(e.engine) + "/" + std::to_string(e.block);
}

class CudaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  }
};

// Scalar view of a per-particle field, for one comparison routine.
template <class T>
double component(const T& v, int c) {
  if constexpr (std::is_same_v<T, Vec3>)
    return c == 0 ? v.x : (c == 1 ? v.y : v.z);
  else
    return double(v);
}

template <class T>
double max_error(const std::vector<T>& cpu, const std::vector<T>& gpu,
                 const std::vector<std::int8_t>& type, bool fluid_only) {
  const int comps = std::is_same_v<T, Vec3> ? 3 : 1;
  double sum2 = 0;
  std::size_t used = 0;
  for (std::size_t i = 0; i < cpu.size(); ++i) {
    if (type[i] == kInactive || (fluid_only && type[i] != kFluid)) continue;
    for (int c = 0; c < comps; ++c) sum2 += component(cpu[i], c) * component(cpu[i], c);
    ++used;
  }
  const double rms = used ? std::sqrt(sum2 / double(used * comps)) : 0;
  double worst = 0;
  for (std::size_t i = 0; i < cpu.size(); ++i) {
    if (type[i] == kInactive || (fluid_only && type[i] != kFluid)) continue;
    for (int c = 0; c < comps; ++c) {
      const double a = component(cpu[i], c), b = component(gpu[i], c);
      const double scale = std::max(std::abs(a), kFloor * rms);
      if (scale == 0) continue;
      worst = std::max(worst, std::abs(a - b) / scale);
    }
  }
  return worst;
}

// Runs one neighbour stage on both backends from the same state and compares.
void compare_stage(const Case& c, Stage stage, const EngineCase& e, const std::string& what) {
  SCOPED_TRACE(what + " stage " + stage_name(stage) + " engine " + engine_label(e));
  SolverOptions cpu_opt;
  cpu_opt.engine = "opt1";  // the scalar reference (the SIMD path has its own oracle test)
  SolverOptions gpu_opt;
  gpu_opt.engine = e.engine;
  gpu_opt.block_size = e.block;
  Solver cpu(c, cpu_opt);
  auto gpu = make_solver(Backend::kCuda, c, gpu_opt);
  cpu.sort();
  gpu->sort();
  if (stage == kShift) {  // its free-surface test reads the number density
    cpu.neighbour_pass(kDensity);
    gpu->neighbour_pass(kDensity);
  }
  if (stage == kGradient && c.physics.gradient_form == GradientForm::kMinimum) {
    cpu.neighbour_pass(kMinPressure);  // the minimum form reads it
    gpu->neighbour_pass(kMinPressure);
  }
  cpu.neighbour_pass(stage);
  gpu->neighbour_pass(stage);
  const ParticleSet& pc = cpu.host_particles();
  const ParticleSet& pg = gpu->host_particles();
  ASSERT_EQ(pc.id, pg.id) << "the stable sorts by bucket must give the same order";
  double err = 0;
  if (stage == kDensity) {
    err = max_error(pc.number_density, pg.number_density, pc.type, false);
    // P = rho c^2 (n - n0) / n0 amplifies n's rounding where n ~ n0: judge it against
    // rho c^2, the pressure of a relative compression of one, or against P itself where
    // it is larger, as n is judged against itself. (In a crowded cluster the weight
    // re/r - 1 of a close pair makes n many times n0, and its rounding with it: the warp
    // engine's order failed this check at 1.4e-4 on an H200, 2026-12-17, seed 3239112086,
    // when P was judged against rho c^2 alone; which part failed was not printed then.)
    const double rho_c2 = double(cpu.constants().rho) * cpu.constants().c * cpu.constants().c;
    double pressure_err = 0;
    for (std::size_t i = 0; i < pc.size(); ++i)
      if (pc.type[i] != kInactive)
        pressure_err =
            std::max(pressure_err, std::abs(double(pc.pressure[i]) - pg.pressure[i]) /
                                       std::max(rho_c2, std::abs(double(pc.pressure[i]))));
    std::cout << "  " << what << " density " << engine_label(e) << ": n " << err << ", P "
              << pressure_err << "\n";
    err = std::max(err, pressure_err);
  } else if (stage == kMinPressure) {
    err = max_error(cpu.host_min_pressure(), gpu->host_min_pressure(), pc.type, true);
  } else if (stage == kShift) {
    // The shift is a concentration gradient that cancels to near zero where the particles
    // are regular, so its own size is no scale for rounding: judge it against the
    // largest shift a step may make (shifting_limit l0).
    const double most = c.physics.shifting_limit * c.physics.l0;
    const std::vector<Vec3>& a = cpu.host_accel();
    const std::vector<Vec3>& b = gpu->host_accel();
    for (std::size_t i = 0; i < pc.size(); ++i)
      if (pc.type[i] == kFluid) err = std::max(err, std::sqrt(double(norm2(a[i] - b[i]))) / most);
  } else {
    err = max_error(cpu.host_accel(), gpu->host_accel(), pc.type, true);
  }
  EXPECT_LT(err, kTol);
  std::cout << "  " << what << " " << stage_name(stage) << " " << engine_label(e) << " max rel err "
            << err << "\n";
}

std::vector<Stage> stages_of(Scheme s) {
  if (s == Scheme::kPFlow) return {kDensity, kViscosity, kGradient};
  return {kDensity, kViscosity, kGradient, kMinPressure, kCollision};
}

TEST_F(CudaTest, EveryStageMatchesCpuOnRandomParticles) {
  for (int dim : {2, 3})
    for (Scheme scheme : {Scheme::kPFlow, Scheme::kTextbook}) {
      testing::RandomOptions o;
      o.dim = dim;
      o.scheme = scheme;
      o.count = dim == 3 ? 4000 : 1500;
      o.crowded = o.empty_region = o.on_faces = o.at_edge = true;
      const auto seed = testing::fresh_seed();
      const Case c = testing::random_case(o, seed);
      for (Stage st : stages_of(scheme))
        for (const EngineCase& e : kEngineCases)
          compare_stage(c, st, e, testing::describe(o, seed));
    }
}

// A cluster far beyond the block size and opt2's staging buffer: chunked, nothing lost.
TEST_F(CudaTest, CrowdedBucketsBeyondBlockAndStagingAreExact) {
  testing::RandomOptions o;
  o.count = 2000;
  o.empty_region = true;
  const auto seed = testing::fresh_seed();
  Case c = testing::random_case(o, seed);
  std::mt19937 rng(seed);
  for (int k = 0; k < 12; ++k) testing::detail::add_cluster(c, rng);  // 960 in one bucket
  for (Stage st : {kDensity, kViscosity, kGradient})
    for (const EngineCase& e : kEngineCases)
      compare_stage(c, st, e, "crowded seed=" + std::to_string(seed));
}

// A state in the middle of a dam break, for realistic neighbourhoods.
Case advanced_case(const std::string& name, int steps, const std::vector<std::string>& sets = {}) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + name, sets);
  Solver s(c, {});
  for (int k = 0; k < steps; ++k) s.step();
  s.update_output_fields();
  c.particles = s.host_particles();
  return c;
}

// With the particle shift, whose free-surface test (n < 0.97 n0) is only tried on real
// states: random sets put too many particles within rounding of the threshold.
TEST_F(CudaTest, EveryStageMatchesCpuOnDamBreakParticles) {
  for (const char* name : {"dambreak_small.toml", "textbook_dambreak.toml"}) {
    const Case c = advanced_case(name, 200);
    std::vector<Stage> stages = stages_of(c.physics.scheme);
    stages.push_back(kShift);
    for (Stage st : stages)
      for (const EngineCase& e : kEngineCases) compare_stage(c, st, e, name);
  }
}

// The matrix-corrected gradient (physics.gradient_correction = "matrix"), both schemes'
// default forms and the sum form, every engine. Real states only: random sets put
// particles within rounding of the matrix's fallback threshold, where CPU and GPU may
// decide differently.
const std::vector<std::string> kMatrix{"physics.gradient_correction=\"matrix\""};
TEST_F(CudaTest, CorrectedGradientMatchesCpuOnDamBreakParticles) {
  const std::vector<std::string> sum{kMatrix[0], "physics.pressure_gradient=\"sum\""};
  for (const auto& [name, sets] : {std::pair{"dambreak_small.toml", kMatrix},
                                   {"textbook_dambreak.toml", kMatrix},
                                   {"dambreak_small.toml", sum}}) {
    const Case c = advanced_case(name, 200, sets);
    ASSERT_EQ(c.physics.gradient_correction, GradientCorrection::kMatrix);
    const std::string what = std::string(name) + " " + to_string(c.physics.gradient_form);
    for (const EngineCase& e : kEngineCases) compare_stage(c, kGradient, e, what + " matrix");
  }
}

// Where each particle id sits in a set (ids are 0 .. n-1).
std::vector<int> index_by_id(const ParticleSet& p) {
  std::vector<int> where(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) where[p.id[i]] = int(i);
  return where;
}

// Compares the GPU's current density, viscosity and collision passes with a CPU pass on
// the same positions, freshly sorted; returns the largest relative error of the three.
// (The collision may walk a short list of its own: the pairs then within its distance
// must have been within it plus the skin at the last sort.)
double pass_error_against_fresh_cpu(Solver& gpu, const Case& c) {
  Case now = c;
  now.particles = gpu.host_particles();
  SolverOptions reference;
  reference.engine = "opt1";
  Solver cpu(now, reference);
  cpu.sort();
  double worst = 0;
  for (Stage st : {kDensity, kViscosity, kCollision}) {
    gpu.neighbour_pass(st);
    cpu.neighbour_pass(st);
    const ParticleSet& pg = gpu.host_particles();
    const ParticleSet& pc = cpu.host_particles();
    const std::vector<int> where = index_by_id(pg);
    std::vector<real> gpu_density(pc.size());
    std::vector<Vec3> gpu_accel(pc.size());
    const std::vector<Vec3>& accel = gpu.host_accel();
    for (std::size_t i = 0; i < pc.size(); ++i) {
      gpu_density[i] = pg.number_density[where[pc.id[i]]];
      gpu_accel[i] = accel[where[pc.id[i]]];
    }
    worst =
        std::max(worst, st == kDensity ? max_error(pc.number_density, gpu_density, pc.type, false)
                                       : max_error(cpu.host_accel(), gpu_accel, pc.type, true));
  }
  return worst;
}

// The list and tile engines keep their order (and lists) over several steps: in the
// violent phase of a dam break (the surge hits the far wall), at every step over a
// stretch of steps between sorts, their passes must still see every pair within re.
// Both at the list engine's skin, with which the stretch holds a few sorts.
TEST_F(CudaTest, KeptOrderEnginesBetweenSortsMatchFreshlySortedCpu) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  c.physics.bucket_skin = find_engine(Backend::kCuda, "list").bucket_skin;
  c.physics.bucket_skin_given = true;
  for (const char* engine :
       {"list", "list-tilebuild", "list-lanes4", "list-lanes4-fusedmin-collision",
        "list-lanes4-fusedmin-collision-interleaved", "list-lanes4-fusedmin-densitycollision",
        "list-lanes4-runningmin-densitycollision",
        "list-lanes4-runningmin-densitycollision-fluidindex", "tile"}) {
    SCOPED_TRACE(engine);
    SolverOptions o;
    o.engine = engine;
    auto gpu = make_solver(Backend::kCuda, c, o);
    const int violent = 2500, stretch = 30;
    for (int k = 0; k < violent; ++k) gpu->step();
    const long sorts_before = bench::gpu_sort_count(*gpu);
    double worst = 0;
    for (int k = 0; k < stretch; ++k) {
      gpu->step();
      worst = std::max(worst, pass_error_against_fresh_cpu(*gpu, c));
    }
    const long sorts = bench::gpu_sort_count(*gpu) - sorts_before;
    std::cout << "  " << engine << " engine, t = " << gpu->time() << " s: " << sorts
              << " sorts in steps " << violent << "-" << violent + stretch
              << ", max rel err at every step " << worst << "\n";
    EXPECT_LT(sorts, stretch / 2) << "the engine should keep its order between steps";
    EXPECT_LT(worst, kTol);
  }
}

// The fluid's passes over its index walk the same lists, lane for lane, as over every
// particle: the engine steps as its base to the last bit, into the violent phase, over
// many sorts (particles leaving the domain among them). The full dam break: the index
// is used only where the particles fill the GPU.
TEST_F(CudaTest, FluidIndexEngineStepsAsItsBaseToTheLastBit) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak.toml");
  const std::string base_name = "list-lanes4-runningmin-densitycollision";
  ASSERT_TRUE(find_engine(Backend::kCuda, base_name + "-fluidindex").fluid_index);
  SolverOptions base, indexed;
  base.engine = base_name;
  indexed.engine = base_name + "-fluidindex";
  auto a = make_solver(Backend::kCuda, c, base);
  auto b = make_solver(Backend::kCuda, c, indexed);
  const int steps = 8000;  // t = 0.4 s: the surge has hit the far wall
  for (int k = 0; k < steps; ++k) {
    a->step();
    b->step();
  }
  EXPECT_TRUE(bench::gpu_fluid_indexed(*b)) << "the passes did not walk the index";
  EXPECT_FALSE(bench::gpu_fluid_indexed(*a));
  const ParticleSet& pa = a->host_particles();
  const ParticleSet& pb = b->host_particles();
  ASSERT_EQ(pa.size(), pb.size());
  const auto equal = [](Vec3 u, Vec3 v) { return u.x == v.x && u.y == v.y && u.z == v.z; };
  long differ = 0;
  for (std::size_t i = 0; i < pa.size(); ++i)
    differ += !(pa.id[i] == pb.id[i] && pa.type[i] == pb.type[i] &&
                equal(pa.position[i], pb.position[i]) && equal(pa.velocity[i], pb.velocity[i]) &&
                pa.pressure[i] == pb.pressure[i]);
  EXPECT_EQ(differ, 0) << "particles that differ after " << steps << " steps";
  EXPECT_EQ(bench::gpu_sort_count(*a), bench::gpu_sort_count(*b));
  std::cout << "  " << steps << " steps, t = " << b->time() << " s, " << bench::gpu_sort_count(*b)
            << " sorts: " << differ << " particles differ\n";
}

// The accuracy options on the GPU (the same terms as the CPU's): extrapolated wall and
// dummy pressures after the density pass and the smoothed output pressure, on the 2D
// hydrostatic tank after 100 steps, against the CPU on the same state.
TEST_F(CudaTest, PressureOptionsMatchCpu) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/validation/cases/hydrostatic_2d.toml",
                     {"physics.wall_pressure=\"extrapolated\"", "output.pressure=\"smoothed\""});
  {
    Solver settle(c, {});
    for (int k = 0; k < 100; ++k) settle.step();
    c.particles = settle.host_particles();
  }
  Solver cpu(c, {});
  auto gpu = make_solver(Backend::kCuda, c, {});
  cpu.update_output_fields();
  gpu->update_output_fields();
  const ParticleSet& pc = cpu.host_particles();
  const ParticleSet& pg = gpu->host_particles();
  const std::vector<int> where = index_by_id(pg);
  const double scale = c.physics.rho * 9.81 * std::max(c.column_height, 0.1);  // rho g H
  double worst = 0;
  long walls = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    worst =
        std::max(worst, std::abs(double(pc.pressure[i] - pg.pressure[where[pc.id[i]]])) / scale);
    walls += pc.type[i] != kFluid && pc.pressure[i] > 0;
  }
  std::cout << "  wall pressure extrapolated + smoothed output: " << walls
            << " wall/dummy particles with a pressure, max |cpu - cuda| / (rho g H) " << worst
            << "\n";
  EXPECT_GT(walls, 0);
  EXPECT_LT(worst, kTol);
}

// Whole runs: same active particle count, positions close, surge front within 1 %.
void compare_runs(const std::string& name, int steps, double position_tol,
                  const std::vector<std::string>& sets = {}, const SolverOptions& gpu_opt = {}) {
  SCOPED_TRACE(name);
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + name, sets);
  Solver cpu(c, {});
  auto gpu = make_solver(Backend::kCuda, c, gpu_opt);
  for (int k = 0; k < steps; ++k) {
    cpu.step();
    gpu->step();
  }
  EXPECT_NEAR(cpu.time(), gpu->time(), 1e-9 * cpu.time());
  const ParticleSet& pc = cpu.host_particles();
  const ParticleSet& pg = gpu->host_particles();
  EXPECT_EQ(pc.count(kInactive), pg.count(kInactive));
  const std::vector<int> where = index_by_id(pg);
  double worst = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    const Vec3 d = pc.position[i] - pg.position[where[pc.id[i]]];
    worst = std::max(worst, std::sqrt(double(norm2(d))));
  }
  const double l0 = c.physics.l0;
  std::cout << "  " << name << " after " << steps << " steps: largest position difference "
            << worst / l0 << " l0\n";
  EXPECT_LT(worst, position_tol * l0);
  const double a = c.column_width;
  const double front_cpu = (surge_front(pc, c.physics.l0) - c.wall_face_x) / a;
  const double front_gpu = (surge_front(pg, c.physics.l0) - c.wall_face_x) / a;
  std::cout << "  surge front Z: cpu " << front_cpu << " cuda " << front_gpu << "\n";
  EXPECT_NEAR(front_gpu, front_cpu, 0.01 * front_cpu);
  if (c.physics.density_model != DensityModel::kContinuity) return;
  // The compression's fluid mean: the state the continuity model integrates.
  double mean_cpu = 0, mean_gpu = 0;
  long fluid = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    if (pc.type[i] != kFluid) continue;
    mean_cpu += pc.compression[i];
    mean_gpu += pg.compression[where[pc.id[i]]];
    ++fluid;
  }
  mean_cpu /= double(fluid), mean_gpu /= double(fluid);
  std::cout << "  mean compression: cpu " << mean_cpu << " cuda " << mean_gpu << "\n";
  EXPECT_GT(mean_cpu, 0);  // the column has compressed under its weight
  EXPECT_NEAR(mean_gpu, mean_cpu, 0.02 * mean_cpu);
}

// Chaotic flows amplify float rounding: after a few hundred steps single particles may
// differ by a fraction of l0 while the flow agrees; the bound is half a spacing.
TEST_F(CudaTest, DamBreakSmallRunMatchesCpu) {
  compare_runs("dambreak_small.toml", 300, 0.5);
}
TEST_F(CudaTest, TextbookRunMatchesCpu) {
  compare_runs("textbook_dambreak.toml", 300, 0.5);
}
// Particle shifting on: the default list engine (whose rebuild check must see the shifts)
// and the tile engine, which sorts every step.
TEST_F(CudaTest, DamBreakSmallRunWithCorrectedGradientMatchesCpu) {
  compare_runs("dambreak_small.toml", 300, 0.5, kMatrix);
  compare_runs("textbook_dambreak.toml", 300, 0.5, kMatrix);
  SolverOptions warp;  // the widest accumulator through the warp engine's shuffles
  warp.engine = "warp";
  compare_runs("dambreak_small.toml", 300, 0.5, kMatrix, warp);
}
// The continuity density model (physics/continuity_density.hpp): its pass through the
// default list engine, the warp engine's shuffles (a three-sum accumulator) and the tile
// engine, and the compression it integrates.
TEST_F(CudaTest, DamBreakSmallRunWithContinuityDensityMatchesCpu) {
  const std::vector<std::string> continuity{"physics.density_model=\"continuity\""};
  compare_runs("dambreak_small.toml", 300, 0.5, continuity);
  compare_runs("textbook_dambreak.toml", 300, 0.5, continuity);
  for (const char* engine : {"warp", "tile"}) {
    SolverOptions o;
    o.engine = engine;
    compare_runs("dambreak_small.toml", 300, 0.5, continuity, o);
  }
}
TEST_F(CudaTest, DamBreakSmallRunWithShiftingMatchesCpu) {
  const std::vector<std::string> shifting{"physics.shifting=\"fickian\""};
  compare_runs("dambreak_small.toml", 300, 0.5, shifting);
  SolverOptions tile;
  tile.engine = "tile";
  compare_runs("dambreak_small.toml", 300, 0.5, shifting, tile);
}

}  // namespace
}  // namespace mps

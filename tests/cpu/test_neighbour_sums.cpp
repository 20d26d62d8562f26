// Every neighbour stage of the CPU bucket engine against the O(N^2) double-precision
// oracle, on random particle sets that stress the buckets (crowded, empty, faces,
// domain edges) with all particle types.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "neighbour/bucket_grid.hpp"
#include "physics/lattice.hpp"
#include "physics/pair_terms.hpp"
#include "physics/particle_view.hpp"
#include "support/brute_force.hpp"
#include "support/random_particles.hpp"

namespace mps {
namespace {

using testing::V3;

// Single-precision sums against double: 1e-5 relative per particle, with a floor of
// 1e-5 times the stage's RMS magnitude for sums that nearly cancel.
constexpr double kRelTol = 1e-5;

double magnitude(double v) {
  return std::abs(v);
}
double magnitude(const V3& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}
double difference(double a, double b) {
  return std::abs(a - b);
}
double difference(const V3& a, const V3& b) {
  return magnitude(V3{a[0] - b[0], a[1] - b[1], a[2] - b[2]});
}
V3 to_v3(Vec3 v) {
  return {double(v.x), double(v.y), double(v.z)};
}

// Compares the solver's result, got(k) for its k-th (sorted) particle, with the
// oracle's want[id] wherever want is defined (not NaN). floor: the absolute scale
// below which errors are measured against it instead of the value itself.
template <class T, class Got>
void compare(const std::string& what, const std::vector<T>& want, const std::vector<int>& sorted_of,
             Got got, double floor = 0, double tolerance = kRelTol) {
  double sum2 = 0;
  int valid = 0;
  for (const T& w : want)
    if (magnitude(w) == magnitude(w)) sum2 += magnitude(w) * magnitude(w), ++valid;
  ASSERT_GT(valid, 0) << what << ": no particle takes part";
  const double scale = std::max(floor, std::sqrt(sum2 / valid));
  ASSERT_GT(scale, 0) << what << ": all sums are zero, the test would be vacuous";
  double worst = 0;
  int bad = 0;
  for (std::size_t id = 0; id < want.size(); ++id) {
    if (!(magnitude(want[id]) == magnitude(want[id]))) continue;
    const double err = difference(got(sorted_of[id]), want[id]) /
                       (tolerance * std::max(magnitude(want[id]), scale));
    worst = std::max(worst, err);
    if (err > 1 && ++bad <= 3)
      ADD_FAILURE() << what << ": particle id " << id << " off by " << err << " x tolerance";
  }
  EXPECT_EQ(bad, 0) << what << ": " << bad << " of " << valid << " particles out of tolerance";
  std::cout << "  " << what << ": " << valid << " particles, worst error " << worst * tolerance
            << " (relative)\n";
}

// sorted_of[id] = index of particle id in the solver's order.
std::vector<int> sorted_index(const ParticleSet& sorted) {
  std::vector<int> at(sorted.size(), -1);
  for (std::size_t k = 0; k < sorted.size(); ++k) at[sorted.id[k]] = static_cast<int>(k);
  return at;
}

void expect_same_constants(const StageConstants& k, const PhysicsParams& p) {
  const testing::OracleConstants o = testing::oracle_constants(p);
  EXPECT_NEAR(k.n0_density, o.n0_density, 1e-6 * o.n0_density);
  EXPECT_NEAR(k.n0_gradient, o.n0_gradient, 1e-6 * o.n0_gradient);
  EXPECT_NEAR(k.n0_laplacian, o.n0_laplacian, 1e-6 * o.n0_laplacian);
  EXPECT_NEAR(k.lambda0, o.lambda0, 1e-6 * o.lambda0);
}

// Momentum stages first (they read the case's random pressures), density last.
void check_all_stages(const testing::RandomOptions& options, std::uint32_t seed) {
  const std::string label = testing::describe(options, seed);
  SCOPED_TRACE(label);
  std::cout << label << "\n";
  const Case c = testing::random_case(options, seed);
  const PhysicsParams& prm = c.physics;
  Solver s(c, SolverOptions{});
  s.sort();
  const long active = static_cast<long>(c.particles.size() - c.particles.count(kInactive));
  ASSERT_EQ(s.active_count(), active) << "a particle inside the domain was dropped by the sort";
  expect_same_constants(s.constants(), prm);
  const std::vector<int> at = sorted_index(s.host_particles());
  ASSERT_EQ(std::count(at.begin(), at.end(), -1), 0) << "ids lost in the sort";
  const auto accel = [&](int k) { return to_v3(s.host_accel()[k]); };

  // Both CPU engines: the scalar bucket loop (opt1) and the SIMD rows (default; its own
  // viscosity, collision, gradient in both forms, and density passes).
  for (const char* engine : {"opt1", "simd"}) {
    SolverOptions o;
    o.engine = engine;
    s.set_options(o);
    const std::string e = std::string(" ") + engine;
    s.neighbour_pass(kViscosity);
    compare("viscosity" + e, testing::oracle_viscosity(c.particles, prm), at, accel);
    std::vector<double> pmin;
    if (prm.collision) {  // both schemes: the default scheme has it
      s.neighbour_pass(kCollision);
      compare("collision" + e, testing::oracle_collision(c.particles, prm), at, accel);
    }
    if (prm.gradient_form == GradientForm::kMinimum) {
      s.neighbour_pass(kMinPressure);
      pmin = testing::oracle_min_pressure(c.particles, prm);
      compare("min pressure" + e, pmin, at,
              [&](int k) { return double(s.host_min_pressure()[k]); });
    }
    s.neighbour_pass(kGradient);
    // The corrective matrix's inverse amplifies the single-precision sums' rounding (by up
    // to 1 / det M = 16 in 2D): seen up to 3.4x kRelTol over 80 random sets.
    const bool corrected = prm.gradient_correction == GradientCorrection::kMatrix;
    compare("gradient" + e, testing::oracle_gradient(c.particles, prm, pmin), at, accel, 0,
            corrected ? 10 * kRelTol : kRelTol);
  }

  const std::vector<double> n = testing::oracle_density(c.particles, prm);
  for (const char* engine : {"opt1", "simd"}) {
    SolverOptions o;
    o.engine = engine;
    s.set_options(o);
    s.neighbour_pass(kDensity);
    compare(std::string("number density ") + engine, n, at,
            [&](int k) { return double(s.host_particles().number_density[k]); });
  }
  // Particle shifting reads the density pass's n for its free-surface test (n < 0.97 n0):
  // the oracle takes the pass's own n, and leaves out the particles within rounding of
  // the threshold, which float and double may put on either side (seen once in 90 runs).
  s.neighbour_pass(kShift);
  std::vector<double> n_pass(n.size());
  for (std::size_t id = 0; id < n.size(); ++id)
    n_pass[id] = double(s.host_particles().number_density[at[id]]);
  std::vector<testing::V3> shift = testing::oracle_shift(c.particles, prm, n_pass);
  const double threshold = 0.97 * testing::oracle_constants(prm).n0_density;
  for (std::size_t id = 0; id < n.size(); ++id)
    if (std::abs(n_pass[id] - threshold) < 1e-5 * threshold) shift[id] = {NAN, NAN, NAN};
  // At the free surface the shift loses its normal part, dr - (dr . m / m^2) m, which
  // cancels to near zero where dr is nearly normal: its rounding scales with dr, not with
  // the result. Judged, as the GPU test does, against the largest shift a step may make,
  // at 1e-4: in crowded sets a close pair's unlimited shift is many times the limit, and
  // the float rounding of its projection, done before the limiter, reached 1.2e-5 of the
  // limit once (CI, seed 729891499); a wrong term is off by order one.
  compare("particle shift", shift, at, accel, prm.shifting_limit * prm.l0, 1e-4);
  const testing::OracleConstants k0 = testing::oracle_constants(prm);
  std::vector<double> pressure(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    pressure[i] = testing::oracle_pressure(n[i], c.particles.type[i], prm, k0);
  // P amplifies n's rounding by rho c^2 / n0: measure it against rho c^2 (n = 2 n0).
  compare(
      "pressure", pressure, at, [&](int k) { return double(s.host_particles().pressure[k]); },
      prm.rho * prm.sound_speed * prm.sound_speed);
}

// The GPU default's density pass, which finds the collision in the same walk
// (DensityAndCollisionTerm), summed here over every pair on the host: its number density,
// pressure and velocity after collision against the double-precision oracles.
template <class W>
void check_density_and_collision(const Case& c, const std::string& what) {
  SCOPED_TRACE(what);
  ParticleSet p = c.particles;
  std::vector<Vec3> accel(p.size());
  ParticleView v = host_view(p);
  v.accel = accel.data();
  const DensityAndCollisionTerm<W> term{v, make_stage_constants(c.physics)};
  for (int i = 0; i < v.n; ++i) {
    if (!term.applies(i)) continue;
    const auto self = term.self(i);
    typename DensityAndCollisionTerm<W>::Acc acc{};
    for (int j = 0; j < v.n; ++j)
      if (j != i) term.add(acc, self, term.other(j));
    term.finish(i, self, acc);
  }
  std::vector<int> at(p.size());
  for (std::size_t k = 0; k < at.size(); ++k) at[k] = int(k);  // ids 0..N-1 in order
  const std::vector<double> n = testing::oracle_density(c.particles, c.physics);
  compare(what + ": number density", n, at, [&](int k) { return double(p.number_density[k]); });
  const testing::OracleConstants k0 = testing::oracle_constants(c.physics);
  std::vector<double> pressure(n.size());
  for (std::size_t i = 0; i < n.size(); ++i)  // none of the dummies' own (n: NaN)
    pressure[i] =
        n[i] == n[i] ? testing::oracle_pressure(n[i], c.particles.type[i], c.physics, k0) : n[i];
  compare(
      what + ": pressure", pressure, at, [&](int k) { return double(p.pressure[k]); },
      c.physics.rho * c.physics.sound_speed * c.physics.sound_speed);
  // The velocity after collision, against the oracle's, judged at the field's own scale;
  // the crowded cluster's close pairs make some collide.
  long collided = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    collided += p.type[i] == kFluid && norm2(accel[i] - p.velocity[i]) > real(0);
  EXPECT_GT(collided, 0) << "no pair collided: the collision part would go untested";
  std::cout << "  " << what << ": " << collided << " fluid particles collided\n";
  compare(what + ": velocity after collision", testing::oracle_collision(c.particles, c.physics),
          at, [&](int k) { return to_v3(accel[std::size_t(k)]); });
}

// check(weights, case, label) on a fresh random set of options o in 2D and 3D, for each
// scheme with its weights.
template <class Check>
void for_each_dim_and_scheme(testing::RandomOptions o, const Check& check) {
  for (int dim : {2, 3})
    for (Scheme scheme : {Scheme::kPFlow, Scheme::kTextbook}) {
      o.dim = dim;
      o.scheme = scheme;
      o.count = dim == 3 ? 3000 : 2000;
      const std::uint32_t seed = testing::fresh_seed();
      const Case c = testing::random_case(o, seed);
      const std::string what = testing::describe(o, seed);
      if (scheme == Scheme::kPFlow)
        check(PFlowWeights{}, c, what);
      else
        check(TextbookWeights{}, c, what);
    }
}

TEST(NeighbourSums, DensityAndCollisionInOneWalk) {
  testing::RandomOptions o;
  o.crowded = true;  // close pairs for the collision
  for_each_dim_and_scheme(o, [](auto weights, const Case& c, const std::string& what) {
    ASSERT_TRUE(c.physics.collision);
    check_density_and_collision<decltype(weights)>(c, what);
  });
}

// The GPU's one-walk minimum form (RunningMinimumGradientTerm), summed here over every
// pair on the host as the list engine's 4 lanes do (lane l over every 4th pair, the lanes'
// sums combined pairwise), in both pair orders: its gradient against the double-precision
// oracle's two walks (the least pressure first), at the tolerance the two-walk passes meet.
template <class W>
void check_running_minimum(const Case& c, const std::string& what, bool reversed) {
  SCOPED_TRACE(what);
  ParticleSet p = c.particles;
  std::vector<Vec3> accel(p.size());
  ParticleView v = host_view(p);
  v.accel = accel.data();
  const RunningMinimumGradientTerm<W> term{{v, make_stage_constants(c.physics)}};
  constexpr int kLanes = 4;
  for (int i = 0; i < v.n; ++i) {
    if (!term.applies(i)) continue;
    const auto self = term.self(i);
    RunningMinimumAcc lane[kLanes];
    for (int m = 0; m < v.n; ++m) {
      const int j = reversed ? v.n - 1 - m : m;
      if (j != i) term.add(lane[m % kLanes], self, term.other(j));
    }
    for (int step = 1; step < kLanes; step <<= 1)  // the shuffles' butterfly, lane 0's side
      for (int l = 0; l < kLanes; l += 2 * step) combine(lane[l], lane[l + step]);
    term.finish(i, self, lane[0]);
  }
  std::vector<int> at(p.size());
  for (std::size_t k = 0; k < at.size(); ++k) at[k] = int(k);  // ids 0..N-1 in order
  const std::vector<double> pmin = testing::oracle_min_pressure(c.particles, c.physics);
  compare(what + (reversed ? ": one-walk gradient, pairs reversed" : ": one-walk gradient"),
          testing::oracle_gradient(c.particles, c.physics, pmin), at,
          [&](int k) { return to_v3(accel[std::size_t(k)]); });
}

TEST(NeighbourSums, MinimumGradientInOneWalk) {
  testing::RandomOptions o;
  o.gradient_form = GradientForm::kMinimum;
  o.crowded = o.empty_region = o.on_faces = o.at_edge = true;  // close pairs, lone ones
  for_each_dim_and_scheme(o, [](auto weights, const Case& c, const std::string& what) {
    ASSERT_EQ(c.physics.gradient_form, GradientForm::kMinimum);
    for (bool reversed : {false, true}) check_running_minimum<decltype(weights)>(c, what, reversed);
  });
}

void check_variants(int dim, Scheme scheme, GradientForm form,
                    GradientCorrection correction = GradientCorrection::kNone) {
  testing::RandomOptions base;
  base.dim = dim;
  base.scheme = scheme;
  base.gradient_form = form;
  base.gradient_correction = correction;
  base.count = dim == 3 ? 3000 : 2000;
  testing::RandomOptions crowded_empty = base, faces_edge = base, all = base;
  crowded_empty.crowded = crowded_empty.empty_region = true;
  faces_edge.on_faces = faces_edge.at_edge = true;
  all.crowded = all.empty_region = all.on_faces = all.at_edge = true;
  for (const auto& o : {base, crowded_empty, faces_edge, all})
    for (int repeat = 0; repeat < 2; ++repeat) check_all_stages(o, testing::fresh_seed());
}

TEST(NeighbourSums, PFlow3D) {
  check_variants(3, Scheme::kPFlow, GradientForm::kSum);
}
TEST(NeighbourSums, PFlow2D) {
  check_variants(2, Scheme::kPFlow, GradientForm::kSum);
}
TEST(NeighbourSums, Textbook3D) {
  check_variants(3, Scheme::kTextbook, GradientForm::kMinimum);
}
TEST(NeighbourSums, Textbook2D) {
  check_variants(2, Scheme::kTextbook, GradientForm::kMinimum);
}
// Each scheme's weights with the other's gradient form.
TEST(NeighbourSums, PFlowMinimumGradient3D) {
  check_variants(3, Scheme::kPFlow, GradientForm::kMinimum);
}
TEST(NeighbourSums, PFlowMinimumGradient2D) {
  check_variants(2, Scheme::kPFlow, GradientForm::kMinimum);
}
TEST(NeighbourSums, TextbookSumGradient3D) {
  check_variants(3, Scheme::kTextbook, GradientForm::kSum);
}
// The matrix-corrected gradient (physics.gradient_correction = "matrix"), both forms; the
// SIMD engine runs it on the scalar loop.
TEST(NeighbourSums, CorrectedGradient3D) {
  check_variants(3, Scheme::kPFlow, GradientForm::kSum, GradientCorrection::kMatrix);
  check_variants(3, Scheme::kTextbook, GradientForm::kMinimum, GradientCorrection::kMatrix);
}
TEST(NeighbourSums, CorrectedGradient2D) {
  check_variants(2, Scheme::kPFlow, GradientForm::kMinimum, GradientCorrection::kMatrix);
  check_variants(2, Scheme::kTextbook, GradientForm::kSum, GradientCorrection::kMatrix);
}

// The crowded variant really crowds a bucket beyond the paper's 33, and the empty one
// leaves whole buckets empty: otherwise the tests above would not test them.
TEST(NeighbourSums, VariantsStressTheBuckets) {
  testing::RandomOptions o;
  o.crowded = o.empty_region = true;
  const std::uint32_t seed = testing::fresh_seed();
  SCOPED_TRACE(testing::describe(o, seed));
  Solver s(testing::random_case(o, seed), SolverOptions{});
  s.sort();
  int most = 0, empty = 0;
  for (const Bucket& b : s.grid().buckets()) {
    most = std::max(most, b.count);
    empty += b.count == 0;
  }
  EXPECT_GT(most, 33);
  EXPECT_GE(empty, 8);
}

// The SIMD engine's momentum passes against opt1's on shipped cases a few steps in: the
// oracle has no extrapolated wall pressure (dummies in the gradient), the shipped
// hydrostatic case has; and real states (walls, dummies, a free surface) in 2D and 3D.
// resort = false: the buckets of the last step's sort, the particles moved since, as in a
// step (the kept buckets must still hold every pair).
void expect_simd_matches_opt1(const std::string& file, const std::vector<std::string>& sets,
                              int steps, bool resort = true) {
  SCOPED_TRACE(file + (resort ? "" : ", particles moved since the sort"));
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + file, sets);
  Solver s(c, SolverOptions{});
  for (int k = 0; k < steps; ++k) s.step();
  if (resort) s.sort();
  std::vector<int> at(s.host_particles().size());
  for (std::size_t k = 0; k < at.size(); ++k) at[k] = static_cast<int>(k);
  std::vector<Stage> stages{kViscosity, kGradient};
  if (c.physics.collision) stages.push_back(kCollision);
  for (const Stage stage : stages) {
    SolverOptions o;
    o.engine = "opt1";
    s.set_options(o);
    // The minimum form reads the least pressures of this order (the SIMD gradient finds
    // them itself).
    if (stage == kGradient && c.physics.gradient_form == GradientForm::kMinimum)
      s.neighbour_pass(kMinPressure);
    s.neighbour_pass(stage);
    std::vector<V3> want(at.size(), {testing::detail::kNaN, 0, 0});
    const ParticleSet& p = s.host_particles();
    for (std::size_t k = 0; k < at.size(); ++k)
      if (p.type[k] == kFluid) want[k] = to_v3(s.host_accel()[k]);
    o.engine = "simd";
    s.set_options(o);
    s.neighbour_pass(stage);
    compare(file + " stage " + std::to_string(int(stage)) + " simd vs opt1", want, at,
            [&](int k) { return to_v3(s.host_accel()[k]); });
  }
}

TEST(NeighbourSums, SimdMatchesOpt1OnShippedCases) {
  expect_simd_matches_opt1("hydrostatic.toml", {}, 100);  // extrapolated wall pressure
  expect_simd_matches_opt1("dambreak_2d.toml", {}, 300);
  expect_simd_matches_opt1("dambreak_2d.toml",
                           {"physics.pressure_gradient=\"sum\"", "physics.collision=false"}, 300);
  expect_simd_matches_opt1("dambreak_2d.toml", {}, 300, false);
  expect_simd_matches_opt1("dambreak_small.toml", {}, 150, false);
  expect_simd_matches_opt1("dambreak_2d.toml", {}, 6000, false);  // the violent phase
}

// params.hpp: "particles leaving this box become inactive". The grid is whole buckets
// and so reaches past domain_max; a particle between the two is outside the domain.
TEST(NeighbourSums, ParticleBeyondDomainBoxBecomesInactive) {
  testing::RandomOptions o;
  o.count = 500;
  Case c = testing::random_case(o, 1);
  const double beyond = c.physics.domain_max[0] + 0.25 * testing::detail::bucket_side(c.physics);
  c.particles.add(
      {real(beyond), real(0.5 * c.physics.domain_max[1]), real(0.5 * c.physics.domain_max[2])}, {},
      kFluid);
  Solver s(c, SolverOptions{});
  ASSERT_GT(s.grid().geometry().nx * s.grid().side(), beyond) << "the grid should reach past it";
  s.sort();
  const ParticleSet& p = s.host_particles();
  const auto last_id = static_cast<std::int64_t>(c.particles.size() - 1);
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (p.id[k] == last_id) {
      EXPECT_EQ(p.type[k], kInactive) << "x = " << beyond << " > domain_max";
    }
  }
}

// The sort orders by bucket and, within each, by x slice (sort_key_of), stably: the
// GPU's list build reads a row's slices as contiguous runs. Checked against each
// particle's own position, independently of the keys the sort computed.
TEST(NeighbourSums, SortOrdersEachBucketBySlicesAlongX) {
  testing::RandomOptions o;
  o.count = 4000;
  o.crowded = o.on_faces = o.at_edge = true;
  const Case c = testing::random_case(o, 7);
  Solver s(c, SolverOptions{});
  s.sort();
  const ParticleSet& p = s.host_particles();
  const GridGeometry& g = s.grid().geometry();
  const double side = s.grid().side();
  long last_key = -1, last_id = -1;
  std::vector<long> in_slice(kSlicesPerBucket, 0);
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (p.type[k] == kInactive) continue;
    const int key = sort_key_of(p.position[k], g);
    ASSERT_GE(key, 0) << "an active particle outside the grid";
    EXPECT_EQ(key / kSlicesPerBucket, bucket_of(p.position[k], g));
    // The position within the key's slice, in double: from the key's bucket's low x face
    // (to rounding: a particle a hair below a face may go to either side).
    const int slice = key % kSlicesPerBucket, ix = (key / kSlicesPerBucket) % g.nx;
    const double within = (double(p.position[k].x) - double(g.origin_x)) / side - ix;
    EXPECT_NEAR(within, (slice + 0.5) / kSlicesPerBucket, 0.5 / kSlicesPerBucket + 1e-5);
    EXPECT_GE(key, last_key) << "sorted position " << k;
    if (key == last_key) {
      EXPECT_GT(p.id[k], last_id) << "the sort is not stable at " << k;
    }
    ++in_slice[std::size_t(slice)];
    last_key = key;
    last_id = p.id[k];
  }
  for (int slice = 0; slice < kSlicesPerBucket; ++slice)
    EXPECT_GT(in_slice[std::size_t(slice)], 100) << "slice " << slice << " holds too few to test";
}

}  // namespace
}  // namespace mps

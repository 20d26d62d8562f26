// The corrected pressure gradient (physics.gradient_correction = "matrix", docs/physics.md
// section 11): exact for a linear pressure on a perturbed lattice where the uncorrected
// form is not, unchanged on the regular lattice, falling back without NaN where the
// matrix is near-singular, and a hydrostatic tank stays at rest with it. (Its pass against
// the O(N^2) oracle: NeighbourSums.Corrected*, test_neighbour_sums.cpp.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "physics/lattice.hpp"
#include "physics/pair_terms.hpp"
#include "support/all_pairs.hpp"

namespace mps {
namespace {

using testing::all_pairs;

// Fluid particles with a pressure field, and the arrays the gradient terms read.
struct Particles {
  PhysicsParams prm;
  StageConstants k;
  std::vector<Vec3> pos, vel, accel;
  std::vector<real> pressure, number_density, min_pressure;
  std::vector<std::int8_t> type;

  Particles(int dim, Scheme scheme, GradientForm form) {
    prm.dim = dim;
    prm.scheme = scheme;
    prm.gradient_form = form;
    prm.gravity = {0, 0, 0};
    k = make_stage_constants(prm);
  }
  void add(Vec3 r) {
    pos.push_back(r);
    type.push_back(kFluid);
  }
  ParticleView view() {
    const std::size_t n = pos.size();
    vel.assign(n, Vec3{});
    accel.assign(n, Vec3{});
    number_density.assign(n, real(0));
    min_pressure.assign(n, real(0));
    pressure.resize(n);
    ParticleView v;
    v.pos = pos.data();
    v.vel = vel.data();
    v.accel = accel.data();
    v.pressure = pressure.data();
    v.number_density = number_density.data();
    v.min_pressure = min_pressure.data();
    v.type = type.data();
    v.n = int(n);
    return v;
  }
  // accel = -grad P / rho by the configured form, corrected or not.
  void gradient(GradientCorrection correction) {
    const ParticleView v = view();
    if (prm.gradient_form == GradientForm::kMinimum) all_pairs(MinPressureTerm{v, k}, v.n);
    with_gradient_term(prm.scheme, prm.gradient_form, correction, v, k,
                       [&](auto term) { all_pairs(term, v.n); });
  }
};

// A side^dim lattice of spacing l0, each particle moved by up to `amplitude` l0 along each
// axis (seeded).
Particles perturbed_lattice(int dim, Scheme scheme, GradientForm form, double amplitude) {
  Particles p(dim, scheme, form);
  const int side = dim == 3 ? 14 : 30, nz = dim == 3 ? side : 1;
  const double l0 = p.prm.l0;
  std::mt19937 rng(2011);
  std::uniform_real_distribution<double> u(-amplitude * l0, amplitude * l0);
  for (int a = 0; a < side; ++a)
    for (int b = 0; b < side; ++b)
      for (int c = 0; c < nz; ++c)
        p.add({real(a * l0 + u(rng)), real(b * l0 + u(rng)), dim == 3 ? real(c * l0 + u(rng)) : 0});
  return p;
}

// P = a + b.x on every particle.
constexpr double kOffset = 1000;  // [Pa]
Vec3 slope(int dim) {
  return {3.0e4f, -2.0e4f, dim == 3 ? 1.5e4f : 0.0f};  // [Pa/m]: 300 Pa per l0 along x
}
void set_linear_pressure(Particles& p) {
  const Vec3 b = slope(p.prm.dim);
  for (std::size_t i = 0; i < p.pos.size(); ++i)
    p.pressure[i] = real(kOffset + double(dot(b, p.pos[i])));
}

// |accel + b / rho| / |b / rho| over the particles a full support away from the lattice's
// faces: the largest and the root mean square.
struct Errors {
  double worst = 0, rms = 0;
};
bool interior(const Particles& p, Vec3 r) {
  const double margin = (p.prm.re_gradient + 0.5) * p.prm.l0;
  const double far = (p.prm.dim == 3 ? 13 : 29) * p.prm.l0 - margin;
  return r.x > margin && r.x < far && r.y > margin && r.y < far &&
         (p.prm.dim == 2 || (r.z > margin && r.z < far));
}
double relative_error(const Particles& p, std::size_t i) {
  const Vec3 b = slope(p.prm.dim);
  const Vec3 e = p.accel[i] + (real(1 / p.prm.rho) * b);
  return std::sqrt(double(norm2(e)) / double(norm2(b))) * p.prm.rho;
}
Errors interior_errors(const Particles& p) {
  Errors e;
  int n = 0;
  for (std::size_t i = 0; i < p.pos.size(); ++i) {
    if (!interior(p, p.pos[i])) continue;
    const double err = relative_error(p, i);
    e.worst = std::max(e.worst, err);
    e.rms += err * err;
    ++n;
  }
  EXPECT_GT(n, 100) << "too few interior particles: the test would be vacuous";
  e.rms = std::sqrt(e.rms / std::max(n, 1));
  return e;
}

// The pair term the matrix makes exact is P_j - P_i: the minimum form's with its reference
// Phat_i set to P_i itself. accel of the configured terms on a linear field, with Phat_i =
// P_i where `own_reference`, else MinPressureTerm's.
Errors linear_field_errors(Particles& p, GradientCorrection correction, bool own_reference) {
  const ParticleView v = p.view();
  set_linear_pressure(p);
  if (own_reference)
    std::copy(p.pressure.begin(), p.pressure.end(), p.min_pressure.begin());
  else
    all_pairs(MinPressureTerm{v, p.k}, v.n);
  with_gradient_form(p.prm.scheme, GradientForm::kMinimum, v, p.k, [&](auto term) {
    if (correction == GradientCorrection::kMatrix)
      all_pairs(CorrectedGradientTerm<decltype(term)>{term}, v.n);
    else
      all_pairs(term, v.n);
  });
  return interior_errors(p);
}

void report(const std::string& what, const Errors& plain, const Errors& corrected) {
  std::cout << "  " << what << ": relative error worst / rms uncorrected " << plain.worst << " / "
            << plain.rms << ", corrected " << corrected.worst << " / " << corrected.rms << "\n";
}

// P_j - P_i: exact with the matrix on any arrangement, off by a clear margin without.
TEST(GradientCorrection, LinearFieldExactOnPerturbedLatticeDifferenceForm) {
  for (const int dim : {2, 3})
    for (const Scheme scheme : {Scheme::kPFlow, Scheme::kTextbook})
      for (const double amplitude : {0.2, 0.3}) {
        const std::string what = std::to_string(dim) + "D " + to_string(scheme) + " " +
                                 std::to_string(amplitude) + " l0, P_j - P_i";
        SCOPED_TRACE(what);
        Particles p = perturbed_lattice(dim, scheme, GradientForm::kMinimum, amplitude);
        const Errors plain = linear_field_errors(p, GradientCorrection::kNone, true);
        const Errors corrected = linear_field_errors(p, GradientCorrection::kMatrix, true);
        report(what, plain, corrected);
        EXPECT_LT(corrected.worst, 1e-4);
        EXPECT_GT(plain.worst, 0.05) << "the uncorrected form should be off by a clear margin";
      }
}

// The minimum form proper, Phat_i = min P: its sum is that of P_j - P_i plus
// (P_i - Phat_i) sum_j r_ij w / r^2, the form's own push away from crowded neighbours,
// which is not zero on a perturbed lattice and which the matrix does not remove (it is not
// part of a linear field's gradient). The correction still brings the error down.
TEST(GradientCorrection, MinimumFormKeepsItsOwnTermOnPerturbedLattice) {
  for (const int dim : {2, 3})
    for (const Scheme scheme : {Scheme::kPFlow, Scheme::kTextbook}) {
      const std::string what = std::to_string(dim) + "D " + to_string(scheme) + " 0.25 l0, minimum";
      SCOPED_TRACE(what);
      Particles p = perturbed_lattice(dim, scheme, GradientForm::kMinimum, 0.25);
      const Errors plain = linear_field_errors(p, GradientCorrection::kNone, false);
      const Errors corrected = linear_field_errors(p, GradientCorrection::kMatrix, false);
      report(what, plain, corrected);
      EXPECT_LT(corrected.rms, plain.rms);
      EXPECT_GT(corrected.rms, 0.05) << "if it were exact, the test and the docs should say so";
    }
}

// On the regular lattice M = 1: the correction changes nothing, in either form.
TEST(GradientCorrection, RegularLatticeUnchanged) {
  for (const int dim : {2, 3})
    for (const GradientForm form : {GradientForm::kSum, GradientForm::kMinimum}) {
      SCOPED_TRACE(std::to_string(dim) + "D " + to_string(form));
      Particles p = perturbed_lattice(dim, Scheme::kPFlow, form, 0.0);
      p.view();
      set_linear_pressure(p);
      p.gradient(GradientCorrection::kNone);
      const std::vector<Vec3> plain = p.accel;
      p.gradient(GradientCorrection::kMatrix);
      const double scale = std::sqrt(double(norm2(slope(dim)))) / p.prm.rho;
      for (std::size_t i = 0; i < plain.size(); ++i)
        if (interior(p, p.pos[i])) {
          ASSERT_LT(std::sqrt(double(norm2(p.accel[i] - plain[i]))), 1e-5 * scale) << i;
          ASSERT_LT(relative_error(p, i), 5e-4) << i;
        }
    }
}

// The sum form's P_i + P_j is 2 P_i + (P_j - P_i): the matrix makes the second part exact;
// the first, 2 P_i times the first moment, is the form's own and stays. With P_i = 0 the
// corrected sum is exact: P = b.(x - x_i) for each particle i in turn.
TEST(GradientCorrection, SumFormExactWhereItsOwnPressureVanishes) {
  for (const int dim : {2, 3}) {
    Particles p = perturbed_lattice(dim, Scheme::kPFlow, GradientForm::kSum, 0.25);
    const ParticleView v = p.view();
    const Vec3 b = slope(dim);
    const SumGradientTerm<PFlowWeights> plain{{v, p.k}};
    const CorrectedGradientTerm<SumGradientTerm<PFlowWeights>> corrected{plain};
    Errors e_plain, e_corrected;
    int n = 0;
    for (int i = 0; i < v.n; i += 7) {
      if (!interior(p, p.pos[i])) continue;
      for (std::size_t j = 0; j < p.pos.size(); ++j)
        p.pressure[j] = real(double(dot(b, p.pos[j] - p.pos[i])));
      const auto at_i = [&](const auto& term) {
        const auto self = term.self(i);
        typename std::decay_t<decltype(term)>::Acc acc{};
        for (int j = 0; j < v.n; ++j) term.add(acc, self, term.other(j));
        term.finish(i, self, acc);
        return relative_error(p, std::size_t(i));
      };
      for (auto [e, err] : {std::pair{&e_plain, at_i(plain)}, {&e_corrected, at_i(corrected)}}) {
        e->worst = std::max(e->worst, err);
        e->rms += err * err;
      }
      ++n;
    }
    ASSERT_GT(n, 10);
    e_plain.rms = std::sqrt(e_plain.rms / n);
    e_corrected.rms = std::sqrt(e_corrected.rms / n);
    report(std::to_string(dim) + "D pflow 0.25 l0, sum with P_i = 0", e_plain, e_corrected);
    EXPECT_LT(e_corrected.worst, 1e-4);
    EXPECT_GT(e_plain.worst, 0.05);
  }
}

// An isolated particle with too few neighbours for the matrix (none, one, two along a
// line, and in 3D two off a line) keeps the uncorrected gradient, finite; two neighbours
// off a line in 2D determine a linear field, and the matrix is kept there.
TEST(GradientCorrection, NearSingularMatrixFallsBackWithoutNaN) {
  const double l0 = PhysicsParams{}.l0;
  struct Layout {
    const char* name;
    std::vector<Vec3> neighbours;
    bool corrected_2d;
  };
  const real h = real(0.8 * l0), g = real(1.3 * l0);
  const std::vector<Layout> layouts = {
      {"none", {}, false},
      {"one", {{h, 0, 0}}, false},
      {"two along a line", {{h, 0, 0}, {-g, 0, 0}}, false},
      {"two off a line", {{h, 0, 0}, {0, g, 0}}, true},
  };
  for (const int dim : {2, 3})
    for (const GradientForm form : {GradientForm::kSum, GradientForm::kMinimum})
      for (const Layout& layout : layouts) {
        SCOPED_TRACE(std::to_string(dim) + "D " + to_string(form) + ", " + layout.name);
        Particles p(dim, Scheme::kPFlow, form);
        p.add({0, 0, 0});
        for (const Vec3 r : layout.neighbours) p.add(r);
        p.view();
        set_linear_pressure(p);
        p.gradient(GradientCorrection::kNone);
        const Vec3 plain = p.accel[0];
        p.gradient(GradientCorrection::kMatrix);
        const Vec3 a = p.accel[0];
        ASSERT_TRUE(std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z));
        if (dim == 2 && layout.corrected_2d) {  // the matrix is kept
          EXPECT_GT(std::sqrt(norm2(a - plain)), 1e-3f * std::sqrt(norm2(plain)));
        } else {  // the same sum (the sum form's factor rounds in another order)
          EXPECT_LE(std::sqrt(norm2(a - plain)), 1e-6f * std::sqrt(norm2(plain)));
        }
      }
}

// The 2D validation tank at rest, a few hundred steps with the correction: nothing blows
// up or leaves, and the water stays near rest.
TEST(GradientCorrection, Hydrostatic2DRunsWithTheMatrix) {
  for (const char* form : {"minimum", "sum"}) {
    SCOPED_TRACE(form);
    const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/validation/cases/hydrostatic_2d.toml",
                             {"physics.gradient_correction=\"matrix\"",
                              std::string("physics.pressure_gradient=\"") + form + "\""});
    ASSERT_EQ(c.physics.gradient_correction, GradientCorrection::kMatrix);
    const std::size_t fluid = c.particles.count(kFluid);
    Solver s(c, SolverOptions{});
    double fastest = 0;
    for (int k = 0; k < 400; ++k) {
      s.step();
      ASSERT_TRUE(std::isfinite(s.last_max_speed())) << "step " << k;
      fastest = std::max(fastest, double(s.last_max_speed()));
    }
    std::cout << "  hydrostatic_2d, " << form << " form with the matrix: t = " << s.time()
              << " s, fastest fluid speed " << fastest << " m/s\n";
    EXPECT_EQ(s.host_particles().count(kFluid), fluid);
    // the start from zero pressure rings: sqrt(2 g l0) = 0.3 m/s is a particle falling
    // one spacing, far above that ringing, far below a blow-up
    EXPECT_LT(fastest, 0.3);
  }
}

TEST(GradientCorrection, CaseKey) {
  const std::string file = std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml";
  EXPECT_EQ(load_case(file).physics.gradient_correction, GradientCorrection::kNone);
  EXPECT_EQ(load_case(file, {"physics.gradient_correction=\"none\""}).physics.gradient_correction,
            GradientCorrection::kNone);
  EXPECT_THROW(load_case(file, {"physics.gradient_correction=\"khayyer\""}), CaseError);
}

}  // namespace
}  // namespace mps

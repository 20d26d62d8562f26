// Proc 0: n0 and lambda0 against the reference table of physics.md, the stage
// constants built from them, and the weight functions' support.
#include <gtest/gtest.h>

#include <cmath>

#include "physics/lattice.hpp"
#include "physics/pair_terms.hpp"

namespace mps {
namespace {

struct TableRow {
  int dim;
  double re;
  int neighbours;
  double n0_textbook, lambda0_textbook, n0_pflow, lambda0_pflow;  // lambda0 in l0^2
};

// physics.md, "Reference values for tests" (independently computed).
constexpr TableRow kTable[] = {
    {2, 2.1, 12, 6.5397, 1.3884, 2.9477, 1.2246},
    {2, 3.1, 28, 18.9764, 2.4485, 9.9632, 1.8682},
    {2, 4.0, 44, 35.6092, 3.7071, 19.8597, 2.6593},
    {3, 2.1, 32, 14.4186, 1.7017, 5.6695, 1.4478},
    {3, 3.1, 122, 54.3212, 3.2434, 24.3281, 2.4328},
    {3, 4.0, 250, 123.9916, 5.2120, 57.6317, 3.7110},
};

// The table has 4 decimals: 1e-4 relative, with half a unit of the last digit as floor.
void expect_close(double got, double want) {
  EXPECT_NEAR(got, want, std::max(1e-4 * std::abs(want), 5e-5));
}

TEST(Lattice, TableOfPhysicsNotes) {
  for (const TableRow& row : kTable) {
    SCOPED_TRACE(::testing::Message() << "d=" << row.dim << " re/l0=" << row.re);
    const LatticeSums tb = lattice_sums(row.dim, row.re, Scheme::kTextbook, WeightRole::kDensity);
    const LatticeSums pf = lattice_sums(row.dim, row.re, Scheme::kPFlow, WeightRole::kDensity);
    EXPECT_EQ(tb.neighbours, row.neighbours);
    EXPECT_EQ(pf.neighbours, row.neighbours);
    expect_close(tb.n0, row.n0_textbook);
    expect_close(tb.lambda0_over_l0sq, row.lambda0_textbook);
    expect_close(pf.n0, row.n0_pflow);
    expect_close(pf.lambda0_over_l0sq, row.lambda0_pflow);
    // the Laplacian shares the density weight in both schemes
    const LatticeSums lap = lattice_sums(row.dim, row.re, Scheme::kPFlow, WeightRole::kLaplacian);
    expect_close(lap.n0, row.n0_pflow);
  }
}

// The p-flow gradient weight re/r - r/re has no table entry: sum it here directly.
TEST(Lattice, PFlowGradientWeightSum) {
  double n0 = 0;
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j)
      for (int k = -3; k <= 3; ++k) {
        const double r = std::sqrt(double(i * i + j * j + k * k));
        if (r > 0 && r < 2.1) n0 += 2.1 / r - r / 2.1;
      }
  const LatticeSums g = lattice_sums(3, 2.1, Scheme::kPFlow, WeightRole::kGradient);
  EXPECT_NEAR(g.n0, n0, 1e-9 * n0);
  EXPECT_EQ(g.neighbours, 32);
}

TEST(Lattice, StageConstantsUseTheTableInMetres) {
  PhysicsParams p;
  p.dim = 3;
  p.scheme = Scheme::kPFlow;
  p.l0 = 0.005;
  p.re_density = 2.1;
  p.re_gradient = 3.1;
  p.re_laplacian = 4.0;
  p.sound_speed = 12;
  p.collision_distance = 0.9;
  const StageConstants k = make_stage_constants(p);
  const double rel = 1e-4;
  EXPECT_NEAR(k.re_density, 2.1 * p.l0, 1e-6 * p.l0);
  EXPECT_NEAR(k.re_gradient, 3.1 * p.l0, 1e-6 * p.l0);
  EXPECT_NEAR(k.re_laplacian, 4.0 * p.l0, 1e-6 * p.l0);
  EXPECT_NEAR(k.n0_density, 5.6695, rel * 5.6695);  // table row d=3, re=2.1
  EXPECT_NEAR(k.n0_laplacian, 57.6317, rel * 57.6317);
  const double lambda0 = 3.7110 * p.l0 * p.l0;  // table row d=3, re=4.0, in m^2
  EXPECT_NEAR(k.lambda0, lambda0, rel * lambda0);
  EXPECT_NEAR(k.n0_gradient, lattice_sums(3, 3.1, Scheme::kPFlow, WeightRole::kGradient).n0,
              1e-6 * k.n0_gradient);
  EXPECT_EQ(k.dim, 3);
  EXPECT_FLOAT_EQ(k.c, 12.0f);
  EXPECT_NEAR(k.collision_distance, 0.9 * p.l0, 1e-6 * p.l0);

  p.dim = 2;
  p.scheme = Scheme::kTextbook;
  p.re_laplacian = 3.1;
  const StageConstants t = make_stage_constants(p);
  EXPECT_NEAR(t.n0_density, 6.5397, rel * 6.5397);
  EXPECT_NEAR(t.n0_gradient, 18.9764, rel * 18.9764);  // textbook: one weight for all
  EXPECT_NEAR(t.lambda0, 2.4485 * p.l0 * p.l0, rel * 2.4485 * p.l0 * p.l0);
}

// Every weight is positive inside its support and vanishes at r = re (no jump at the
// cut-off, so the sums are continuous in the positions).
template <class W>
void expect_support(double re) {
  EXPECT_NEAR(W::density(re, re), 0.0, 1e-12);
  EXPECT_NEAR(W::gradient(re, re), 0.0, 1e-12);
  EXPECT_NEAR(W::laplacian(re, re), 0.0, 1e-12);
  for (double r = 0.05 * re; r < 0.999 * re; r += 0.05 * re) {
    EXPECT_GT(W::density(r, re), 0.0) << "r/re=" << r / re;
    EXPECT_GT(W::gradient(r, re), 0.0) << "r/re=" << r / re;
    EXPECT_GT(W::laplacian(r, re), 0.0) << "r/re=" << r / re;
    // decreasing: nearer neighbours weigh more
    EXPECT_GT(W::density(r, re), W::density(r + 0.01 * re, re));
  }
}

TEST(Weights, VanishAtRadiusPositiveInside) {
  expect_support<PFlowWeights>(0.021);
  expect_support<TextbookWeights>(0.021);
  EXPECT_FLOAT_EQ(PFlowWeights::density(1.0f, 2.0f), 0.5f);   // 2 + 1/2 - 2
  EXPECT_FLOAT_EQ(PFlowWeights::gradient(1.0f, 2.0f), 1.5f);  // 2 - 1/2
  EXPECT_FLOAT_EQ(TextbookWeights::density(1.0f, 2.0f), 1.0f);
}

}  // namespace
}  // namespace mps

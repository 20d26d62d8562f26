// The CPU engine's results do not depend on the thread count or the OpenMP schedule:
// each particle's sum runs over its neighbours in a fixed order, whoever computes it.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mps/solver.hpp"

namespace mps {
namespace {

// 0.07 s of dambreak_2d: the column has started to collapse (about 2 cm).
constexpr long kSteps = 1000;

Case dambreak_2d(const std::string& scheme) {
  return load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                   {"case.scheme=\"" + scheme + "\""});
}

// The state after kSteps, indexed by particle id. Constructing a Solver sets the
// (process-wide) OpenMP thread count and schedule.
ParticleSet run(const Case& c, const SolverOptions& options) {
  Solver s(c, options);
  for (long k = 0; k < kSteps; ++k) s.step();
  s.update_output_fields();
  const ParticleSet& sorted = s.host_particles();
  ParticleSet by_id = sorted;
  for (std::size_t k = 0; k < sorted.size(); ++k) {
    const auto i = static_cast<std::size_t>(sorted.id[k]);
    by_id.position[i] = sorted.position[k];
    by_id.velocity[i] = sorted.velocity[k];
    by_id.pressure[i] = sorted.pressure[k];
    by_id.type[i] = sorted.type[k];
    by_id.id[i] = sorted.id[k];
  }
  return by_id;
}

// Bitwise equality is expected; 1e-6 relative is the most this test tolerates.
void expect_close(real got, real want, const char* what, std::size_t id) {
  EXPECT_LE(std::abs(got - want), 1e-6f * std::max(std::abs(want), 1e-6f))
      << what << " of particle id " << id << ": " << got << " vs " << want;
}

void expect_same(const ParticleSet& got, const ParticleSet& want) {
  ASSERT_EQ(got.size(), want.size());
  std::size_t bitwise = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    ASSERT_EQ(got.type[i], want.type[i]) << "particle id " << i;
    expect_close(got.position[i].x, want.position[i].x, "x", i);
    expect_close(got.position[i].y, want.position[i].y, "y", i);
    expect_close(got.velocity[i].x, want.velocity[i].x, "u", i);
    expect_close(got.velocity[i].y, want.velocity[i].y, "v", i);
    expect_close(got.pressure[i], want.pressure[i], "pressure", i);
    bitwise += got.position[i].x == want.position[i].x && got.position[i].y == want.position[i].y &&
               got.velocity[i].x == want.velocity[i].x && got.velocity[i].y == want.velocity[i].y &&
               got.pressure[i] == want.pressure[i];
  }
  EXPECT_EQ(bitwise, want.size()) << "close but not bitwise equal";
}

SolverOptions options(int threads, Schedule schedule, int chunk) {
  SolverOptions o;
  o.threads = threads;
  o.schedule = schedule;
  o.chunk = chunk;
  return o;
}

// Both schemes, so that every neighbour stage (collision, minimum pressure) is covered.
void expect_independent(const std::string& scheme) {
  SCOPED_TRACE(scheme);
  const Case c = dambreak_2d(scheme);
  const ParticleSet reference = run(c, options(1, Schedule::kStatic, 1));
  // the water must have moved, or equality would be trivial
  double moved = 0;
  for (std::size_t i = 0; i < c.particles.size(); ++i)
    moved = std::max(moved, double(std::abs(reference.position[i].y - c.particles.position[i].y)));
  EXPECT_GT(moved, 2 * c.physics.l0);
  {
    SCOPED_TRACE("2 threads, dynamic");
    expect_same(run(c, options(2, Schedule::kDynamic, 1)), reference);
  }
  {
    SCOPED_TRACE("2 threads, guided, chunk 4");
    expect_same(run(c, options(2, Schedule::kGuided, 4)), reference);
  }
}

TEST(ThreadIndependence, PFlow) {
  expect_independent("pflow");
}
TEST(ThreadIndependence, Textbook) {
  expect_independent("textbook");
}

}  // namespace
}  // namespace mps

// [particles] jitter and jitter_seed (src/case/fluid_jitter.hpp): the generated fluid
// moved off its lattice by a seeded amount, the same start for the same seed, the walls
// left where they are, and the keys' errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "case/fluid_jitter.hpp"
#include "mps/case.hpp"
#include "support/case_errors.hpp"

namespace mps {
namespace {

const std::string kTank = R"([case]
name = "jitter"
dim = 3
[particles]
spacing = 0.01
[physics]
sound_speed = 10
gravity = [0, 0, -9.81]
[time]
end = 0.1
[tank]
interior = [0.05, 0.04, 0.06]
[fluid]
size = [0.02, 0.04, 0.03]
)";

bool same(Vec3 a, Vec3 b) {
  return a.x == b.x && a.y == b.y && a.z == b.z;
}

Case jittered(double amplitude, unsigned seed) {
  return parse_case(kTank, "jitter.toml",
                    {"particles.jitter=" + std::to_string(amplitude),
                     "particles.jitter_seed=" + std::to_string(seed)});
}

TEST(FluidJitter, MovesEachFluidParticleWithinTheAmplitudeAndNoWallParticle) {
  const Case lattice = parse_case(kTank, "jitter.toml");
  const Case c = jittered(0.1, 3);
  ASSERT_EQ(c.particles.size(), lattice.particles.size());
  const double bound = 0.1 * lattice.physics.l0 * (1 + 1e-6);
  double largest = 0;
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    const Vec3 d = c.particles.position[i] - lattice.particles.position[i];
    const double m =
        std::max({std::abs(double(d.x)), std::abs(double(d.y)), std::abs(double(d.z))});
    if (c.particles.type[i] != kFluid) {
      EXPECT_EQ(m, 0.0) << "particle " << i << " is not fluid";
      continue;
    }
    EXPECT_LE(m, bound) << "particle " << i;
    largest = std::max(largest, m);
  }
  // 72 particles x 3 axes of a uniform draw: the largest is near the bound, not 0.
  EXPECT_GT(largest, 0.5 * bound);
}

TEST(FluidJitter, SameSeedSameStartAnotherSeedAnother) {
  const Case a = jittered(1e-4, 5), b = jittered(1e-4, 5), other = jittered(1e-4, 6);
  bool differs = false;
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    EXPECT_TRUE(same(a.particles.position[i], b.particles.position[i])) << i;
    differs = differs || !same(a.particles.position[i], other.particles.position[i]);
  }
  EXPECT_TRUE(differs);
}

// The case key and the function (which the tests' ensembles use) give the same start.
TEST(FluidJitter, CaseKeyIsTheFunction) {
  Case by_hand = parse_case(kTank, "jitter.toml");
  jitter_fluid(by_hand.particles, by_hand.physics.l0, by_hand.physics.dim, 0.25, 9);
  const Case by_key = jittered(0.25, 9);
  for (std::size_t i = 0; i < by_key.particles.size(); ++i)
    EXPECT_TRUE(same(by_key.particles.position[i], by_hand.particles.position[i])) << i;
}

TEST(FluidJitter, BadValuesAreRefusedWithTheirKey) {
  testing::expect_case_error(kTank, "jitter.toml",
                             {"key 'particles.jitter'", "must be in [0, 0.5)"},
                             {"particles.jitter=0.5"});
  testing::expect_case_error(kTank, "jitter.toml", {"key 'particles.jitter'"},
                             {"particles.jitter=-0.1"});
  testing::expect_case_error(kTank, "jitter.toml", {"key 'particles.jitter_seed'", "moves nothing"},
                             {"particles.jitter_seed=4"});
  testing::expect_case_error(kTank, "jitter.toml", {"key 'particles.jitter_seed'"},
                             {"particles.jitter=0.1", "particles.jitter_seed=-1"});
}

}  // namespace
}  // namespace mps

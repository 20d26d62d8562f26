// Bit-for-bit comparison of particle sets, and the fixture of tests that need a GPU.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/particles.hpp"
#include "mps/solver.hpp"
#include "solver/engine_table.hpp"

namespace mps::testing {

// "" when a and b hold the same particles in the same order, every field bit for bit;
// else what differs first.
inline std::string field_difference(const ParticleSet& a, const ParticleSet& b) {
  if (a.size() != b.size())
    return "sizes " + std::to_string(a.size()) + " and " + std::to_string(b.size());
  std::string out;
  for_each_field(
      [&](const char* name, const auto& x, const auto& y) {
        if (out.empty() && std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) != 0)
          out = std::string("field ") + name + " differs";
      },
      a, b);
  return out;
}

// A CUDA solver on the case's particles with these options, and the physics a run with
// them takes (the engine's bucket skin where the case sets none).
inline std::unique_ptr<Solver> gpu_solver(const Case& c, const SolverOptions& o) {
  ParticleSet particles = c.particles;
  return make_solver(Backend::kCuda,
                     physics_for(Backend::kCuda, o, c.physics, long(c.particles.size())),
                     std::move(particles), o, {});
}

// Advances s by `steps` steps, however many each launch takes (a looping GPU solver stops
// at its rebuilds); the steps done, fewer only if a launch made none.
inline long advance_steps(Solver& s, long steps) {
  long done = 0;
  while (done < steps) {
    const long made = s.advance(1e9, steps - done, 1e9);
    if (made <= 0) break;
    done += made;
  }
  return done;
}

// Expects run b to be run a to the last bit: its time, its rebuilds and every field.
inline void expect_same_run(Solver& a, Solver& b) {
  EXPECT_EQ(b.time(), a.time());
  EXPECT_EQ(b.rebuild_count(), a.rebuild_count());
  const ParticleSet expected = a.host_particles();
  EXPECT_EQ(field_difference(expected, b.host_particles()), "");
}

// Skips visibly where no GPU is found.
class GpuTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  }
};

}  // namespace mps::testing

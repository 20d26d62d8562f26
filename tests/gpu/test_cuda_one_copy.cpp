// One copy of the particle fields on the GPU (the largest runs): the sort gathers them
// field by field in place instead of into a second copy, and the run steps through the
// same states bit for bit as with two; with the steps looping on the GPU and from the
// host, for the default engine and the leanest (tile), into the violent phase.
#include <gtest/gtest.h>

#include <cstring>
#include <iostream>
#include <string>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "solver/engine_table.hpp"

namespace mps {
namespace {

std::unique_ptr<Solver> gpu_solver(const Case& c, const std::string& engine, bool one_copy,
                                   bool loop) {
  SolverOptions o;
  o.engine = engine;
  o.one_copy = one_copy;
  o.steps_on_gpu = loop;
  ParticleSet particles = c.particles;
  return make_solver(Backend::kCuda, physics_for(Backend::kCuda, o, c.physics),
                     std::move(particles), o, {});
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(CudaOneCopy, RunMatchesTwoCopiesBitForBit) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  constexpr long kSteps = 1200;
  for (const char* engine : {"", "tile"})
    for (bool loop : {true, false}) {
      SCOPED_TRACE(std::string(*engine ? engine : "default") + (loop ? ", loop" : ", host"));
      auto two = gpu_solver(c, engine, false, loop);
      auto one = gpu_solver(c, engine, true, loop);
      ASSERT_NE(one->backend_name().find("one copy"), std::string::npos) << one->backend_name();
      EXPECT_EQ(two->advance(1e9, kSteps, 1e9), kSteps);
      long done = 0;
      while (done < kSteps) done += one->advance(1e9, kSteps - done, 1e9);
      EXPECT_EQ(one->time(), two->time());
      EXPECT_EQ(one->rebuild_count(), two->rebuild_count());
      const ParticleSet a = two->host_particles();
      const ParticleSet& b = one->host_particles();
      EXPECT_TRUE(same_bits(a.position, b.position));
      EXPECT_TRUE(same_bits(a.velocity, b.velocity));
      EXPECT_TRUE(same_bits(a.pressure, b.pressure));
      EXPECT_TRUE(same_bits(a.id, b.id));
      EXPECT_TRUE(same_bits(a.type, b.type));
      std::cout << "  " << (*engine ? engine : "default") << (loop ? " loop" : " host") << ": "
                << kSteps << " steps, " << one->rebuild_count() << " rebuilds\n";
    }
}

}  // namespace
}  // namespace mps

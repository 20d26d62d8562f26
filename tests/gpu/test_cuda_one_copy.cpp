// One copy of the particle fields on the GPU (the largest runs): the sort gathers them
// field by field in place instead of into a second copy, and the run steps through the
// same states bit for bit as with two; with the steps looping on the GPU and from the
// host, for the default engine and the leanest (tile), into the violent phase.
#include <gtest/gtest.h>

#include <iostream>
#include <string>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

std::unique_ptr<Solver> gpu_solver(const Case& c, const std::string& engine, bool one_copy,
                                   bool loop) {
  SolverOptions o;
  o.engine = engine;
  o.one_copy = one_copy;
  o.steps_on_gpu = loop;
  return testing::gpu_solver(c, o);
}

using CudaOneCopy = testing::GpuTest;

TEST_F(CudaOneCopy, RunMatchesTwoCopiesBitForBit) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  constexpr long kSteps = 1200;
  for (const char* engine : {"", "tile"})
    for (bool loop : {true, false}) {
      SCOPED_TRACE(std::string(*engine ? engine : "default") + (loop ? ", loop" : ", host"));
      auto two = gpu_solver(c, engine, false, loop);
      auto one = gpu_solver(c, engine, true, loop);
      ASSERT_NE(one->backend_name().find("one copy"), std::string::npos) << one->backend_name();
      EXPECT_EQ(two->advance(1e9, kSteps, 1e9), kSteps);
      testing::advance_steps(*one, kSteps);
      testing::expect_same_run(*two, *one);
      std::cout << "  " << (*engine ? engine : "default") << (loop ? " loop" : " host") << ": "
                << kSteps << " steps, " << one->rebuild_count() << " rebuilds\n";
    }
}

}  // namespace
}  // namespace mps

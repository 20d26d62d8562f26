// The engine table's entries hold together: one default a backend, unique names, and the
// GPU list options only where the passes that read them exist (cuda/pressure_gradient.cu).
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "solver/engine_table.hpp"

namespace mps {
namespace {

TEST(EngineTable, OneDefaultABackendAndUniqueNames) {
  for (Backend b : {Backend::kCpu, Backend::kCuda}) {
    int defaults = 0;
    std::set<std::string> names;
    for (const EngineEntry& e : kEngines) {
      if (e.backend != b) continue;
      defaults += e.is_default ? 1 : 0;
      EXPECT_TRUE(names.insert(e.name).second) << e.name << " twice";
    }
    EXPECT_EQ(defaults, 1);
  }
}

// The least pressure found within the gradient's one walk is a list-engine option over
// the least pressure found in the gradient pass (engine_config would drop it otherwise).
TEST(EngineTable, RunningMinimumEnginesFindTheLeastPressureInTheirListPass) {
  int engines = 0;
  for (const EngineEntry& e : kEngines) {
    if (!e.least_pressure_running) continue;
    ++engines;
    EXPECT_EQ(e.backend, Backend::kCuda) << e.name;
    EXPECT_EQ(e.engine, Engine::kList) << e.name;
    EXPECT_TRUE(e.least_pressure_first) << e.name;
  }
  EXPECT_GE(engines, 1);
}

// The fluid index is the list engine's (its builds write it, its lanes kernel reads it),
// and the GPU default is its base engine but for the index: the GPU test that they step
// alike to the last bit compares like with like.
// A default run loads the small modules alone: CUDA loads a module whole at its first
// launch, and the other engines' kernels of the same stages take 23 MB of it
// (profiling/RESULTS.md, twenty-fifth session).
TEST(EngineTable, GpuDefaultsKernelsAreInTheStagesOwnModules) {
  const EngineEntry& d = find_engine(Backend::kCuda, "");
  EXPECT_TRUE(in_stage_modules(d.engine, d.list_lanes)) << d.name;
  int others = 0;
  for (const EngineEntry& e : kEngines)
    if (e.backend == Backend::kCuda && !in_stage_modules(e.engine, e.list_lanes)) ++others;
  EXPECT_GT(others, 0);  // the bucket engines, among them the paper's
}

TEST(EngineTable, FluidIndexDefaultIsItsBaseButForTheIndex) {
  for (const EngineEntry& e : kEngines)
    if (e.fluid_index) {
      EXPECT_EQ(e.engine, Engine::kList) << e.name;
    }
  const EngineEntry& f = find_engine(Backend::kCuda, "");
  const EngineEntry& d = find_engine(Backend::kCuda, "list-lanes4-runningmin-densitycollision");
  EXPECT_EQ(std::string(f.name), std::string(d.name) + "-fluidindex");
  EXPECT_TRUE(f.fluid_index);
  EXPECT_FALSE(d.fluid_index);
  EXPECT_EQ(f.engine, d.engine);
  EXPECT_EQ(f.default_block, d.default_block);
  EXPECT_EQ(f.list_batch, d.list_batch);
  EXPECT_EQ(f.list_compact, d.list_compact);
  EXPECT_EQ(f.bucket_skin, d.bucket_skin);
  EXPECT_EQ(f.list_builder, d.list_builder);
  EXPECT_EQ(f.least_pressure_first, d.least_pressure_first);
  EXPECT_EQ(f.list_lanes, d.list_lanes);
  EXPECT_EQ(f.sorts_when_due, d.sorts_when_due);
  EXPECT_EQ(f.collision_list, d.collision_list);
  EXPECT_EQ(f.list_interleaved, d.list_interleaved);
  EXPECT_EQ(f.collision_in_density, d.collision_in_density);
  EXPECT_EQ(f.small_case_skin, d.small_case_skin);
  EXPECT_EQ(f.least_pressure_running, d.least_pressure_running);
}

}  // namespace
}  // namespace mps

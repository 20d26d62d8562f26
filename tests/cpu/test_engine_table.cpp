// The engine table's entries hold together: one default a backend, unique names, and the
// GPU list options only where the walks that read them exist (cuda/neighbour_engines.cuh).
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

// The within list is written and walked by the list engine's 4 interleaved lanes over
// compact entries (CudaBackend's engine_config refuses others at run time).
TEST(EngineTable, WithinListEnginesWalkFourInterleavedCompactLanes) {
  int engines = 0;
  for (const EngineEntry& e : kEngines) {
    if (!e.within_list) continue;
    ++engines;
    EXPECT_EQ(e.backend, Backend::kCuda) << e.name;
    EXPECT_EQ(e.engine, Engine::kList) << e.name;
    EXPECT_EQ(e.list_lanes, 4) << e.name;
    EXPECT_TRUE(e.list_interleaved) << e.name;
    EXPECT_TRUE(e.list_compact) << e.name;
  }
  EXPECT_GE(engines, 1);
}

// The within-list engine is the default but for its list (the GPU test that they step
// alike to the last bit compares like with like).
TEST(EngineTable, WithinListEngineIsTheGpuDefaultButForItsList) {
  const EngineEntry& d = find_engine(Backend::kCuda, "");
  const EngineEntry& w = find_engine(Backend::kCuda, std::string(d.name) + "-within");
  EXPECT_TRUE(w.within_list);
  EXPECT_FALSE(d.within_list);
  EXPECT_EQ(w.engine, d.engine);
  EXPECT_EQ(w.default_block, d.default_block);
  EXPECT_EQ(w.list_batch, d.list_batch);
  EXPECT_EQ(w.list_compact, d.list_compact);
  EXPECT_EQ(w.bucket_skin, d.bucket_skin);
  EXPECT_EQ(w.list_builder, d.list_builder);
  EXPECT_EQ(w.least_pressure_first, d.least_pressure_first);
  EXPECT_EQ(w.list_lanes, d.list_lanes);
  EXPECT_EQ(w.sorts_when_due, d.sorts_when_due);
  EXPECT_EQ(w.collision_list, d.collision_list);
  EXPECT_EQ(w.list_interleaved, d.list_interleaved);
  EXPECT_EQ(w.collision_in_density, d.collision_in_density);
  EXPECT_EQ(w.small_case_skin, d.small_case_skin);
}

}  // namespace
}  // namespace mps

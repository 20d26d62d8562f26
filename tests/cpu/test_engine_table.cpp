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

}  // namespace
}  // namespace mps

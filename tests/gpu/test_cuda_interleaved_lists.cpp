// Lists interleaved lane by lane, as the default engine's are (EngineEntry::list_interleaved,
// list_slot): each lane of a particle walks the same entries in the same order as from the
// lists laid out row by row, so the runs are the same to the last bit: into the violent
// phase, with the steps looping on the GPU and from the host, for both schemes (the
// textbook case's minimum form walks each list twice).
#include <gtest/gtest.h>

#include <iostream>
#include <string>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

constexpr const char* kRows = "list-lanes4-fusedmin-collision";
constexpr const char* kInterleaved = "list-lanes4-fusedmin-collision-interleaved";

std::unique_ptr<Solver> gpu_solver(const Case& c, const char* engine, bool loop) {
  SolverOptions o;
  o.engine = engine;
  o.steps_on_gpu = loop;
  return testing::gpu_solver(c, o);
}

using CudaInterleavedLists = testing::GpuTest;

TEST_F(CudaInterleavedLists, RunsMatchListsByRowsBitForBit) {
  ASSERT_TRUE(find_engine(Backend::kCuda, "").list_interleaved);
  // dambreak_small and dambreak_2d into the surge against the far wall; the textbook case
  // to its end.
  for (const auto& [name, steps] :
       {std::pair{"dambreak_small.toml", 1500L}, std::pair{"dambreak_2d.toml", 4000L},
        std::pair{"textbook_dambreak.toml", 2000L}})
    for (bool loop : {true, false}) {
      SCOPED_TRACE(std::string(name) + (loop ? ", loop" : ", host"));
      const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + name);
      auto rows = gpu_solver(c, kRows, loop);
      auto interleaved = gpu_solver(c, kInterleaved, loop);
      for (Solver* s : {rows.get(), interleaved.get()}) testing::advance_steps(*s, steps);
      testing::expect_same_run(*rows, *interleaved);
      std::cout << "  " << name << (loop ? " loop" : " host") << ": " << steps << " steps, "
                << interleaved->rebuild_count() << " rebuilds\n";
    }
}

}  // namespace
}  // namespace mps

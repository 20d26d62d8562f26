// Steps run in one CUDA graph that loops on the GPU (cuda/step_loop.hpp) reach the same
// state as the same steps launched one by one from the host, bit for bit: dt, the
// rebuild check and the time are computed on the GPU from the same numbers in the same
// order. Checked in the violent phase of a 2D and a 3D dam break, with many rebuilds
// inside the launches, for the default engine, the plain list, an engine that sorts every
// step and the textbook scheme; and through the runner, whose snapshots must not change.
#include <gtest/gtest.h>

#include <cctype>
#include <iostream>
#include <string>

#include "bench/gpu_bench.hpp"
#include "cpu/test_run_support.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "solver/engine_table.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

std::unique_ptr<Solver> gpu_solver(const Case& c, const std::string& engine, bool loop) {
  SolverOptions o;
  o.engine = engine;
  o.steps_on_gpu = loop;
  return testing::gpu_solver(c, o);
}

struct LoopCase {
  const char* file;
  const char* engine;
  long steps;
};

class CudaStepLoop : public testing::GpuTest, public ::testing::WithParamInterface<LoopCase> {};

TEST_P(CudaStepLoop, LaunchedLoopsMatchHostSteppedRunBitForBit) {
  const LoopCase& lc = GetParam();
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/" + lc.file);
  auto host = gpu_solver(c, lc.engine, false);
  auto loop = gpu_solver(c, lc.engine, true);
  ASSERT_FALSE(host->steps_on_gpu());
  ASSERT_TRUE(loop->steps_on_gpu()) << loop->backend_name();
  for (long k = 0; k < lc.steps; ++k) host->step();
  // Uneven launches, so that rebuilds fall inside them, at their first step and between.
  long done = 0;
  for (long chunk = 1; done < lc.steps; chunk = chunk % 97 + 13)
    done += loop->advance(1e9, std::min(chunk, lc.steps - done), 1e9);
  ASSERT_EQ(done, lc.steps);
  EXPECT_EQ(loop->step_count(), host->step_count());
  EXPECT_EQ(loop->time(), host->time());
  EXPECT_EQ(loop->dt(), host->dt());
  EXPECT_EQ(loop->last_max_speed(), host->last_max_speed());
  EXPECT_EQ(loop->rebuild_count(), host->rebuild_count());
  EXPECT_EQ(loop->active_count(), host->active_count());
  const ParticleSet a = host->host_particles();
  EXPECT_EQ(testing::field_difference(a, loop->host_particles()), "");
  std::cout << "  " << lc.file << " " << lc.engine << ": " << done
            << " steps to t = " << loop->time() << " s, " << loop->rebuild_count() << " rebuilds\n";
}

const LoopCase kLoopCases[] = {
    {"dambreak_2d.toml", "", 4000},  // the default engine, into the violent phase
    {"dambreak_small.toml", "", 1500},      {"dambreak_small.toml", "list", 600},
    {"dambreak_small.toml", "thread", 300},  // sorts every step
    {"textbook_dambreak.toml", "", 2000},    // its whole run to t = 1 s
};
std::string loop_case_name(const ::testing::TestParamInfo<LoopCase>& info) {
  std::string name =
      std::string(info.param.file) + "_" + (*info.param.engine ? info.param.engine : "default");
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}
INSTANTIATE_TEST_SUITE_P(Cases, CudaStepLoop, ::testing::ValuesIn(kLoopCases), loop_case_name);

// A rebuild inside a launch whose list comes out short stops the loop before the step's
// stages; the host grows the list, and the run goes on as the host-stepped one does.
using CudaStepLoopLimits = testing::GpuTest;

TEST_F(CudaStepLoopLimits, ShortListInsideTheLoopGrowsAsFromTheHost) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  auto host = gpu_solver(c, "", false);
  auto loop = gpu_solver(c, "", true);
  for (long k = 0; k < 50; ++k) host->step();
  ASSERT_EQ(loop->advance(1e9, 50, 1e9), 50);
  const int grown = bench::gpu_list_capacity(*host);
  for (Solver* s : {host.get(), loop.get()}) bench::set_gpu_list_capacity(*s, 8);
  for (long k = 0; k < 300; ++k) host->step();
  testing::advance_steps(*loop, 300);
  EXPECT_GE(bench::gpu_list_capacity(*loop), grown / 2) << "the short list did not grow";
  EXPECT_EQ(bench::gpu_list_capacity(*loop), bench::gpu_list_capacity(*host));
  EXPECT_EQ(loop->rebuild_count(), host->rebuild_count());
  EXPECT_EQ(loop->time(), host->time());
  const ParticleSet a = host->host_particles();
  EXPECT_EQ(testing::field_difference(a, loop->host_particles()), "");
}

// A launch stops at its time limit, its step budget and after a step that is too fast.
TEST_F(CudaStepLoopLimits, StopsAtTimeBudgetAndFaultSpeed) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml");
  auto s = gpu_solver(c, "", true);
  EXPECT_EQ(s->advance(1e9, 7, 1e9), 7);
  const double until = s->time() + 10.5 * s->dt();
  const long steps = s->advance(until, 1000, 1e9);
  EXPECT_GE(s->time(), until);
  EXPECT_GT(steps, 0);
  EXPECT_EQ(s->advance(until, 1000, 1e9), 0);  // already there
  // Any motion is faster than a zero fault speed: the first step stops the launch.
  EXPECT_EQ(s->advance(1e9, 1000, 0.0), 1);
  EXPECT_GT(s->last_max_speed(), 0.0);
}

}  // namespace
}  // namespace mps

namespace mps::test {
namespace {

class CudaStepLoopRun : public RunTest {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
    RunTest::SetUp();
  }
};

// The runner's launches stop at every snapshot and checkpoint: the files are the same.
TEST_F(CudaStepLoopRun, SnapshotsMatchHostSteppedRun) {
  const std::string run = "run '" + kCases +
                          "/dambreak_small.toml' --backend cuda --quiet --set output.interval=0.01 "
                          "--checkpoint-every 150 --steps 700 ";
  ASSERT_EQ(mpsflow(run + "--out loop").code, 0);
  ASSERT_EQ(mpsflow(run + "--out host --host-steps").code, 0);
  const auto loop = files_with_prefix(dir_ / "loop", "snap_");
  const auto host = files_with_prefix(dir_ / "host", "snap_");
  ASSERT_EQ(loop.size(), host.size());
  ASSERT_GE(loop.size(), 3u);
  for (std::size_t i = 0; i < loop.size(); ++i) {
    SCOPED_TRACE(loop[i].filename().string());
    expect_same_state(loop[i], host[i]);
  }
  const auto checkpoints = files_with_prefix(dir_ / "loop", "checkpoint_");
  ASSERT_FALSE(checkpoints.empty());
  expect_same_state(checkpoints.back(), files_with_prefix(dir_ / "host", "checkpoint_").back());
}

}  // namespace
}  // namespace mps::test

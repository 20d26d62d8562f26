// Checkpoint and restart through the real binary, on the CPU backend (which sorts every
// step; on the GPU a checkpoint is also a rebuild point of the lists, so there the
// uninterrupted run must checkpoint alike: tests/gpu/test_cuda_restart.cpp): a restarted
// run equals an uninterrupted one to the last bit, continues the folder (numbering, particles.xmf,
// run.log), keeps the newest two checkpoints, and SIGINT / SIGTERM stop with a checkpoint.
#include <chrono>
#include <thread>

#include "test_run_support.hpp"

namespace mps::test {
namespace {

// 900 steps of dambreak_2d at dt = l0 acoustic / c = 6.67e-5 s: seven snapshots.
const std::string kRun =
    "run '" + kCases +
    "/dambreak_2d.toml' --backend cpu --threads 1 --quiet --set output.interval=0.01 ";

class RunRestart : public RunTest {
 protected:
  void expect_same_snapshots(const fs::path& a, const fs::path& b) {
    const auto snaps_a = files_with_prefix(a, "snap_"), snaps_b = files_with_prefix(b, "snap_");
    ASSERT_EQ(snaps_a.size(), snaps_b.size());
    ASSERT_GE(snaps_a.size(), 2u);
    for (std::size_t i = 0; i < snaps_a.size(); ++i) {
      EXPECT_EQ(snaps_a[i].filename(), snaps_b[i].filename());
      expect_same_state(snaps_a[i], snaps_b[i]);
    }
    EXPECT_EQ(xdmf_entries(b), int(snaps_b.size()));
  }
  // Signals a run of 900 steps while it steps: it must checkpoint the current step and
  // exit with 128 + signal; the restart then runs to the end.
  void interrupt_and_restart(int sig) {
    const pid_t pid = spawn(
        dir_, {"run", kCases + "/dambreak_2d.toml", "--backend", "cpu", "--threads", "1", "--quiet",
               "--out", "parts", "--set", "output.interval=0.01", "--steps", "900"});
    // Signal once the run is stepping (its second snapshot exists), however slow the
    // machine is: a signal during start-up is not what this test is about.
    for (int wait = 0; wait < 3000 && !fs::exists(dir_ / "parts" / "snap_000001.h5"); ++wait)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    kill(pid, sig);
    const int code = exit_code(pid);
    if (code == 0) GTEST_SKIP() << "the run finished before the signal";
    ASSERT_EQ(code, 128 + sig);
    const auto checkpoints = files_with_prefix(dir_ / "parts", "checkpoint_");
    ASSERT_EQ(checkpoints.size(), 1u);
    const Result r = mpsflow("run --restart '" + checkpoints[0].string() +
                             "' --backend cpu --threads 1 --quiet --steps 900");
    ASSERT_EQ(r.code, 0) << r.err;
  }
};

TEST_F(RunRestart, RestartedRunIsBitwiseIdenticalAndContinuesTheFolder) {
  ASSERT_EQ(mpsflow(kRun + "--out whole --steps 900").code, 0);
  ASSERT_EQ(mpsflow(kRun + "--out parts --steps 450 --checkpoint-every 150").code, 0);
  const auto first = files_with_prefix(dir_ / "parts", "checkpoint_");
  ASSERT_EQ(first.size(), 2u);  // 300 and 450; 150 was removed
  EXPECT_EQ(first.back().filename(), "checkpoint_0000000450.h5");

  // No --out and no --overwrite: the checkpoint's folder is continued.
  const Result r = mpsflow(
      "run --restart parts/checkpoint_0000000450.h5 --backend cpu --threads 1 --quiet "
      "--steps 900 --checkpoint-every 150");
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_snapshots(dir_ / "whole", dir_ / "parts");
  const auto kept = files_with_prefix(dir_ / "parts", "checkpoint_");
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].filename(), "checkpoint_0000000750.h5");
  EXPECT_EQ(kept[1].filename(), "checkpoint_0000000900.h5");
  const std::string log = slurp(dir_ / "parts" / "run.log");
  EXPECT_NE(log.find("=== restart ==="), std::string::npos);
  EXPECT_NE(log.find("# --set output.interval=0.01"), std::string::npos);
}

// simd-kept sorts only when a pair could have closed the bucket skin, so its sums depend
// on where the last sort was: the checkpoint keeps that sort's positions (not a rebuild
// point), and the uninterrupted run, which wrote none, is matched to the last bit.
// (Before the positions were kept, snapshots after the restart differed in the last bits.)
TEST_F(RunRestart, KeptBucketsRestartBitwiseIdenticalWithoutCheckpointsInTheWholeRun) {
  const std::string kept = kRun + "--engine simd-kept ";
  ASSERT_EQ(mpsflow(kept + "--out whole --steps 900").code, 0);
  ASSERT_EQ(mpsflow(kept + "--out parts --steps 450 --checkpoint-every 150").code, 0);
  const Result r = mpsflow(
      "run --restart parts/checkpoint_0000000450.h5 --backend cpu --threads 1 --quiet "
      "--steps 900 --engine simd-kept");
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_snapshots(dir_ / "whole", dir_ / "parts");
}

TEST_F(RunRestart, EndTimeAndOverridesSurviveARestart) {
  ASSERT_EQ(mpsflow(kRun + "--out whole --end-time 0.03").code, 0);
  ASSERT_EQ(mpsflow(kRun + "--out parts --end-time 0.03 --steps 200 --checkpoint-every 100").code,
            0);
  const Result r =
      mpsflow("run --restart parts/checkpoint_0000000200.h5 --backend cpu --threads 1 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  expect_same_snapshots(dir_ / "whole", dir_ / "parts");
}

TEST_F(RunRestart, SigintAndSigtermWriteACheckpoint) {
  ASSERT_EQ(mpsflow(kRun + "--out whole --steps 900").code, 0);
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig);
    fs::remove_all(dir_ / "parts");
    interrupt_and_restart(sig);
    expect_same_snapshots(dir_ / "whole", dir_ / "parts");
  }
}

}  // namespace
}  // namespace mps::test

// The crash test: SIGKILL a checkpointing run at a random moment, restart from its newest
// checkpoint and compare with a run that never stopped: identical to the last bit (CPU).
#include <chrono>
#include <random>
#include <thread>

#include "test_run_support.hpp"

namespace mps::test {
namespace {

using KillRestart = RunTest;

// 1200 steps of dambreak_2d with a checkpoint every 20 steps and a snapshot every 0.01 s.
std::vector<std::string> run_args(const std::string& out) {
  const std::string args = "--backend cpu --threads 1 --quiet --steps 1200 --checkpoint-every 20";
  std::vector<std::string> v = {"run",   kCases + "/dambreak_2d.toml", "--out", out,
                                "--set", "output.interval=0.01"};
  std::istringstream words(args);
  for (std::string w; words >> w;) v.push_back(w);
  return v;
}

TEST_F(KillRestart, KilledRunRestartsBitwiseIdentical) {
  ASSERT_EQ(exit_code(spawn(dir_, run_args("whole"))), 0);

  const unsigned seed = std::random_device{}();
  std::printf("seed %u\n", seed);
  std::mt19937 rng(seed);
  const pid_t pid = spawn(dir_, run_args("killed"));
  const auto t0 = std::chrono::steady_clock::now();
  while (files_with_prefix(dir_ / "killed", "checkpoint_").empty()) {
    ASSERT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::this_thread::sleep_for(
      std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 400)(rng)));
  kill(pid, SIGKILL);
  const int code = exit_code(pid);
  EXPECT_TRUE(code == 128 + SIGKILL || code == 0) << code;

  const auto checkpoints = files_with_prefix(dir_ / "killed", "checkpoint_");
  ASSERT_FALSE(checkpoints.empty());
  ASSERT_LE(checkpoints.size(), 2u);
  std::printf("restarting from %s\n", checkpoints.back().filename().c_str());
  const Result r = mpsflow("run --restart '" + checkpoints.back().string() +
                           "' --backend cpu --threads 1 --quiet --steps 1200");
  ASSERT_EQ(r.code, 0) << r.err;

  const auto whole = files_with_prefix(dir_ / "whole", "snap_");
  const auto killed = files_with_prefix(dir_ / "killed", "snap_");
  ASSERT_EQ(whole.size(), killed.size());
  expect_same_state(whole.back(), killed.back());
  EXPECT_EQ(xdmf_entries(dir_ / "killed"), int(killed.size()));
}

}  // namespace
}  // namespace mps::test

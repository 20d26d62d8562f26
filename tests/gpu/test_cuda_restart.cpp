// A restarted GPU run continues bit for bit: the list engine keeps its order and lists
// over steps, and every checkpoint is a rebuild point (the next step sorts and rebuilds
// the lists, as a run restarted from that checkpoint does), so the run that wrote the
// checkpoint and the run restarted from it step through the same states.
#include "cpu/test_run_support.hpp"
#include "mps/cuda_backend.hpp"

namespace mps::test {
namespace {

class CudaRestart : public RunTest {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
    RunTest::SetUp();
  }
};

TEST_F(CudaRestart, RestartedListEngineRunIsBitwiseIdentical) {
  const std::string run = "run '" + kCases +
                          "/dambreak_small.toml' --backend cuda --quiet --set output.interval=0.01 "
                          "--checkpoint-every 150 ";
  ASSERT_EQ(mpsflow(run + "--out whole --steps 600").code, 0);
  ASSERT_EQ(mpsflow(run + "--out parts --steps 300").code, 0);
  const Result r = mpsflow(
      "run --restart parts/checkpoint_0000000300.h5 --backend cuda --quiet --steps 600 "
      "--checkpoint-every 150");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto whole = files_with_prefix(dir_ / "whole", "snap_");
  const auto parts = files_with_prefix(dir_ / "parts", "snap_");
  ASSERT_EQ(whole.size(), parts.size());
  ASSERT_GE(whole.size(), 2u);
  for (std::size_t i = 0; i < whole.size(); ++i) {
    SCOPED_TRACE(whole[i].filename().string());
    expect_same_state(whole[i], parts[i]);
  }
}

}  // namespace
}  // namespace mps::test

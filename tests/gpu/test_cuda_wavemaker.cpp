// The piston wave maker (cases/wavemaker2d.toml, shortened: tests/support/wave_flume.hpp)
// against linear wave-maker theory, H = 3.05 cm, at half and a quarter of the case's
// spacing: the check (the height 0.6 m from the piston within 10 %), which CI's
// CPU cannot afford (tests/cpu/test_wavemaker.cpp runs 0.02 m, where it is not met).
//
// On the CPU (docs/physics.md "Open questions", "Wave maker height"), with the case's
// matrix-corrected gradient and extrapolated wall pressure, H / theory at 0.6 m is 0.87
// at l0 = 0.02 m and 0.88-0.945 in three runs at 0.01 m, the mean over the gauges 0.85
// and 0.88-0.92: the deficit falls with the spacing, slower than first order, so 5 mm
// may still miss the 10 % that 2.5 mm should meet.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "mps/cuda_backend.hpp"
#include "support/wave_flume.hpp"

namespace mps {
namespace {

class CudaWavemaker : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA GPU found: GPU tests skipped";
  }
};

// Gauges from 0.3 m (1.5 h: the first evanescent mode, k1 = 14.3 /m, is down to e^-4.3)
// to 1.2 m (its far wall's reflection returns after the 4 s run), fitted from 2 s on.
const std::vector<double> kGauges = {0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2};

struct FlumeRun {
  double l0 = 0;
  std::vector<wave_flume::GaugeHeight> heights;
  wave_flume::Decay decay;
};

FlumeRun run_flume(double l0) {
  const Case c = wave_flume::short_flume(l0);
  const double theory = wave_flume::theory_height(c);
  auto s = make_solver(Backend::kCuda, c, {});
  FlumeRun run{l0, wave_flume::run_and_fit(*s, c, kGauges, 2.0), {}};
  if (run.heights.size() != kGauges.size()) return run;
  run.decay = wave_flume::exponential_fit(run.heights);
  wave_flume::report(l0, run.heights, run.decay, theory);
  return run;
}

// At l0 = 5 and 2.5 mm (40 and 80 particles over the depth): the height at 0.6 m within
// the 10 % of theory, and the damping along the flume within it over those 0.6 m
// (linear theory: none).
TEST_F(CudaWavemaker, WaveHeightAtTheGaugeMatchesLinearTheory) {
  for (double l0 : {0.005, 0.0025}) {
    SCOPED_TRACE("l0 = " + std::to_string(l0));
    const FlumeRun run = run_flume(l0);
    ASSERT_EQ(run.heights.size(), kGauges.size()) << "the run stopped with a non-finite speed";
    const double theory = wave_flume::theory_height(wave_flume::short_flume(l0));
    EXPECT_NEAR(run.heights[2].height, theory, 0.1 * theory);  // x = 0.6 m
    EXPECT_LT(run.decay.rate, -std::log(0.9) / 0.6);
  }
}

}  // namespace
}  // namespace mps

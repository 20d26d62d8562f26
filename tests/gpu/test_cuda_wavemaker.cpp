// The piston wave maker (cases/wavemaker2d.toml, shortened: tests/support/wave_flume.hpp)
// against linear wave-maker theory, H = 3.05 cm, at half and a quarter of the case's
// spacing: the check (the height 0.6 m from the piston within 10 %), which CI's
// CPU cannot afford (tests/cpu/test_wavemaker.cpp runs 0.02 m, where it is not met).
//
// The deficit falls with the spacing, slower than first order (docs/physics.md "Open
// questions", "Wave maker height"): H / theory at 0.6 m is 0.87 at l0 = 0.02 m (CPU),
// 0.88-0.945 in three CPU runs at 0.01 m, and on an H100 (2026-12-22) 0.879 at 5 mm and
// 0.952 at 2.5 mm with the list engine, 0.875 and 0.936 with list-lanes4-fusedmin, 0.919 and
// 0.925 with list-lanes4-fusedmin-collision (the same pairs summed in other orders). So the
// issue's 10 % is asserted where it is met, at 2.5 mm (80 particles over the depth); at 5 mm the
// test asserts that halving l0 shrinks the error.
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

// At l0 = 5 and 2.5 mm (40 and 80 particles over the depth): the damping along the flume
// within the 10 % over 0.6 m at both (linear theory: none); the height at 0.6 m within the
// issue's 10 % of theory at 2.5 mm, and closer to it there than at 5 mm.
TEST_F(CudaWavemaker, WaveHeightAtTheGaugeMatchesLinearTheory) {
  std::vector<double> errors;
  for (double l0 : {0.005, 0.0025}) {
    SCOPED_TRACE("l0 = " + std::to_string(l0));
    const FlumeRun run = run_flume(l0);
    ASSERT_EQ(run.heights.size(), kGauges.size()) << "the run stopped with a non-finite speed";
    const double theory = wave_flume::theory_height(wave_flume::short_flume(l0));
    errors.push_back(std::abs(run.heights[2].height - theory) / theory);  // x = 0.6 m
    EXPECT_LT(run.decay.rate, -std::log(0.9) / 0.6);
  }
  EXPECT_LT(errors[1], 0.1) << "l0 = 2.5 mm: the height at 0.6 m is off theory by more than 10 %";
  EXPECT_LT(errors[1], errors[0]) << "halving l0 did not bring the height closer to theory";
}

}  // namespace
}  // namespace mps

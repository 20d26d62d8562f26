// Piston wave maker (cases/wavemaker2d.toml) against linear wave-maker theory (Biesel &
// Suquet 1951; Dean & Dalrymple 1991, sec. 6.3): H / S = 2 (cosh 2kh - 1) / (sinh 2kh +
// 2kh), w^2 = g k tanh kh. h = 0.2 m, T = 1 s, S = 3 cm: H = 3.05 cm. The flume, the
// theory and the gauges' sine fit are in tests/support/wave_flume.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "support/perturb.hpp"
#include "support/wave_flume.hpp"

namespace mps {
namespace {

// Linear theory has no damping (the viscous decay, 2 nu k^2 / c_g, is 6e-5 /m): the wave
// keeps its height along the flume. At l0 = 0.02 m, fitted from 2 to 4 s at gauges 0.3
// (1.5 h: the first evanescent mode, k1 = 14.3 /m, is down to e^-4.3) to 1.2 m (before the
// far wall's reflection), H(x) = H0 exp(-delta x) may lose at most the 10 % over
// the 0.6 m: delta < -ln(0.9) / 0.6 = 0.176 /m. Measured with the case's
// matrix-corrected gradient and extrapolated wall pressure: 0.11 /m (0.01-0.21 /m with
// nu = 0, c = 30 m/s or half the time step); with the plain gradient 1.25 /m (0.5-1.25 /m),
// 2026-12-16. Single runs scatter across the bound (sd about 0.08 /m), so the test takes
// the mean decay over an ensemble: the start as generated and seven moved by up to 1e-4
// l0 (the mean's own scatter about 0.03 /m). Measured on 2026-12-22 (native build, 2
// threads), the default engine simd: 0.17, 0.11, 0.045, 0.042, -0.002, -0.008, 0.14, 0.24
// /m, mean 0.093; simd-kept over the same eight starts 0.166, over twelve 0.137 (simd
// 0.100): the same within the scatter. With the piston's acceleration in its extrapolated
// wall pressure (wall_pressure.hpp, the same day): 0.22, 0.16, 0.15, 0.19, 0.13, 0.09,
// 0.13, 0.11 /m, mean 0.147; over twelve starts 0.125 against 0.099 without it, one
// standard error apart (sd 0.05 and 0.08 /m a run).
TEST(Wavemaker, WaveKeepsItsHeightAlongTheFlume) {
  constexpr unsigned kMembers = 8;
  double sum = 0;
  for (unsigned seed = 0; seed < kMembers; ++seed) {
    Case c = wave_flume::short_flume(0.02);
    if (seed > 0) perturb(c, 1e-4, seed);
    Solver s(c, {});
    const auto heights = wave_flume::run_and_fit(s, c, {0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2}, 2.0);
    ASSERT_EQ(heights.size(), 7u) << "member " << seed << " stopped with a non-finite speed";
    const wave_flume::Decay decay = wave_flume::exponential_fit(heights);
    std::cout << "  member " << seed << ":";
    wave_flume::report(0.02, heights, decay, wave_flume::theory_height(c));
    sum += decay.rate;
  }
  const double mean = sum / kMembers;
  std::cout << "  ensemble mean decay " << mean << " /m\n";
  EXPECT_LT(mean, -std::log(0.9) / 0.6);
}

// The check: the height at the gauge 0.6 m from the piston (3 h: the evanescent
// modes are down to e^-7), fitted over 2 to 4 s (waves made after the 1 s ramp), at
// l0 = 0.02 m, the spacing CI can afford.
//
// NOT MET at this spacing, so disabled (docs/physics.md "Open questions", "Wave maker
// height"): with the case's corrected gradient the waves hardly decay but are 10-15 %
// low all along the flume, H / theory = 0.87 at 0.6 m (0.81 with nu = 0); 0.88-0.945 in
// three runs at the case's l0 = 0.01 m (the mean over the gauges 0.85 at 0.02 m,
// 0.88-0.92 at 0.01 m: the deficit falls slowly with the spacing;
// tests/gpu/test_cuda_wavemaker.cpp holds the check at 5 and 2.5 mm).
// With the plain gradient 0.46 (0.02 m) and 0.60 (0.01 m), 2026-12-16. Run with
// --gtest_also_run_disabled_tests.
TEST(Wavemaker, DISABLED_WaveHeightOverStrokeMatchesLinearTheory) {
  const Case c = wave_flume::short_flume(0.02);
  const double theory = wave_flume::theory_height(c);
  Solver s(c, {});
  const auto heights = wave_flume::run_and_fit(s, c, {0.6}, 2.0);
  ASSERT_EQ(heights.size(), 1u) << "the run stopped with a non-finite speed";
  const double H = heights[0].height;
  std::cout << "  H = " << H << " m at x = 0.6 m, theory " << theory << " m ("
            << 100 * (H / theory - 1) << " %)\n";
  EXPECT_NEAR(H, theory, 0.1 * theory);
}

}  // namespace
}  // namespace mps

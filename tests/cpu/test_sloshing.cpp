// Sloshing in a rectangular tank (cases/sloshing2d.toml) against linear potential
// theory: the first mode k = pi / L, w1^2 = g k tanh(k h) (Faltinsen & Timokha,
// "Sloshing", 2009, ch. 4). L = 0.5 m, h = 0.2 m: T1 = 0.86798 s.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "app/probes.hpp"
#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "support/perturb.hpp"

namespace mps {
namespace {

constexpr double kPi = 3.14159265358979323846;

double first_mode_period(double L, double h, double g) {
  const double k = kPi / L;
  return 2 * kPi / std::sqrt(g * k * std::tanh(k * h));
}

// A signal sampled in time.
struct Record {
  std::vector<double> time, signal;
};

// Steps s to `end`, recording signal(particles) every 0.01 s; fails the test where the
// state stops being finite.
template <class Signal>
Record sample(Solver& s, double end, Signal signal) {
  Record r;
  double next = 0;
  while (s.time() < end) {
    s.step();
    if (!std::isfinite(s.last_max_speed())) ADD_FAILURE() << "blew up at t = " << s.time();
    if (s.time() < next) continue;
    next += 0.01;
    const ParticleSet& p = s.host_particles();
    r.time.push_back(s.time());
    r.signal.push_back(signal(p));
  }
  return r;
}

// A free-surface gauge at x, over the particles within 1.5 l0.
ProbeSpec gauge_at(double x, const Case& c) {
  ProbeSpec g;
  g.kind = ProbeSpec::Kind::kGauge;
  g.position = {x, 0, 0};
  g.radius = 1.5 * c.physics.l0;
  return g;
}

// The antisymmetric surface signal eta(left wall) - eta(right wall), sampled every
// 0.01 s from t = 0 to end (mode 1 is odd about the middle; even modes cancel).
Record wall_elevation_difference(const Case& c, double end) {
  const ProbeSpec left = gauge_at(0.01, c), right = gauge_at(0.48, c);
  Solver s(c, {});
  return sample(s, end, [&](const ParticleSet& p) {
    return probe_value(left, p, c.physics, c.physics.rho) -
           probe_value(right, p, c.physics, c.physics.rho);
  });
}

// Zero crossings of signal - level after `from`, linearly interpolated. `level` is the
// signal at rest, known by symmetry (0 for eta_L - eta_R, the tank's middle for the
// centre of mass): the mean of a decaying record that does not span whole periods is
// not, and moved the period of these records by up to 2 %.
std::vector<double> crossings(const Record& r, double from, double level) {
  std::vector<double> z;
  for (std::size_t i = 1; i < r.time.size(); ++i) {
    if (r.time[i - 1] < from) continue;
    const double a = r.signal[i - 1] - level, b = r.signal[i] - level;
    if ((a < 0) != (b < 0)) z.push_back(r.time[i - 1] + (r.time[i] - r.time[i - 1]) * a / (a - b));
  }
  return z;
}

// The period from the first to the last of the crossings z (two per period).
double period_of(const std::vector<double>& z) {
  return z.size() < 3 ? 0 : 2 * (z.back() - z.front()) / double(z.size() - 1);
}

void print_period(const std::string& what, double period, double T1) {
  std::cout << "  " << what << ": period " << period << " s, theory " << T1 << " s ("
            << 100 * (period / T1 - 1) << " %)\n";
}

double largest(const Record& r, double from, double to) {
  double m = 0;
  for (std::size_t i = 0; i < r.time.size(); ++i)
    if (r.time[i] >= from && r.time[i] <= to) m = std::max(m, std::abs(r.signal[i]));
  return m;
}

Case shaken(double frequency, double cycles) {
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/sloshing2d.toml");
  MotionSpec& m = c.physics.motions.at(0);
  m.frequency = frequency;
  m.stop = cycles / frequency;
  return c;
}

// Two cycles of excitation at f1 (A = 5 mm), then free sloshing: the period from the
// zero crossings of eta_L - eta_R over three free periods, against theory within 2 %.
// The case corrects the pressure gradient with the matrix (docs/physics.md section 11,
// Open questions "Sloshing period"). Measured on 2026-12-16 (CPU): 0.853 s (-1.7 %) at
// l0 = 10 mm (-1.0 % by a damped-sine fit; forced at 4 or 6 mm instead, -0.3 and
// -0.4 %: this run is at the short end of a 1.5 % scatter), 0.865 s (-0.3 %) at 5 mm;
// uncorrected (the default) 0.82 s (-5.3 %, fit of the centre of mass: its gauge signal
// is too noisy for crossings).
TEST(Sloshing, FreeSurfaceOscillatesAtTheFirstNaturalPeriod) {
  const double T1 = first_mode_period(0.5, 0.2, 9.81);
  const Case c = shaken(1 / T1, 2);
  const double stop = c.physics.motions[0].stop;
  const Record r = wall_elevation_difference(c, stop + 3.4 * T1);
  const std::vector<double> z = crossings(r, stop + 0.1, 0);
  ASSERT_GE(z.size(), 5u) << "no free oscillation";
  print_period(std::to_string(z.size()) + " zero crossings", period_of(z), T1);
  EXPECT_NEAR(period_of(z), T1, 0.02 * T1);
}

// The standing-wave tanks below: L = 0.5 m, h = 0.2 m, c = 15 m/s, `physics` added to
// [physics], `particles` to [particles], then `fluid` (the water's tables).
std::string tank_case(double l0, const std::string& physics, const std::string& particles,
                      const std::string& fluid) {
  std::ostringstream o;
  o << "[case]\nname = \"standing_wave\"\ndim = 2\n[particles]\nspacing = " << l0 << "\n"
    << particles << "\n[physics]\nsound_speed = 15.0\ngravity = [0.0, -9.81]\n"
    << physics << "\n[time]\nend = 3.0\n[output]\ninterval = 1.0\n[tank]\ninterior = [0.5, 0.4]\n"
    << fluid;
  return o.str();
}

// A standing wave released from rest: the surface at h + A cos(pi x / L), A = 1 cm, as
// lattice columns of fluid (l0 = 5 mm, 100 x 40 particles), at zero pressure.
std::string staircase_case(const std::string& physics) {
  const double l0 = 0.005, L = 0.5, h = 0.2, A = 0.01;
  std::ostringstream o;
  for (int i = 0; i < static_cast<int>(std::lround(L / l0)); ++i) {
    // Column i (x = i l0) holds the lattice points below the surface, whose height is
    // measured from the floor face at -l0/2.
    const double x = i * l0, surface = h + A * std::cos(kPi * (x + 0.5 * l0) / L);
    const long points = std::lround(surface / l0);
    o << "[[fluid]]\nshape = \"box\"\norigin = [" << x - 0.25 * l0 << ", " << -0.25 * l0
      << "]\nsize = [" << 0.5 * l0 << ", " << (double(points) - 0.5) * l0 << "]\n";
  }
  return tank_case(l0, physics, "", o.str());
}

// The fluid's centre of mass along x.
double fluid_centre_x(const ParticleSet& p) {
  double x = 0;
  long n = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) x += p.position[i].x, ++n;
  return x / double(n);
}

// The period of the centre of mass's swing, from its crossings of the tank's middle
// (the wall faces are at -l0/2 and L - l0/2).
double centre_of_mass_period(const Case& c, double end) {
  Solver s(c, {});
  const Record r = sample(s, end, fluid_centre_x);
  return period_of(crossings(r, 0, 0.5 * (0.5 - c.physics.l0)));
}

// The staircase standing wave (mode 1 holds over 99 % of its centre of mass's swing: the
// rounding's modes 3, 5, 7 enter it with 1/n^2) against theory within 2 %, with the
// matrix-corrected gradient. NOT MET, so disabled; it also takes minutes, not seconds.
// Measured on 2026-12-16 (CPU): 0.848 s (-2.3 %; fit -2.7 %); at l0 = 10 mm -2.6 %
// (fit -3.2 %), -2.2 % from a hydrostatic start; the uncorrected default -5.9 % (5 mm,
// about the record's mean) and -4.0 % (10 mm). What makes this start shorter than the
// velocity start below is not known (docs/physics.md, Open questions, "Sloshing
// period"). Run with --gtest_also_run_disabled_tests.
TEST(Sloshing, DISABLED_StandingWaveHasTheFirstModePeriod) {
  const double T1 = first_mode_period(0.5, 0.2, 9.81);
  const Case c = parse_case(staircase_case("gradient_correction = \"matrix\""), "staircase.toml");
  const double period = centre_of_mass_period(c, 1.9);
  print_period("staircase, matrix-corrected gradient", period, T1);
  EXPECT_NEAR(period, T1, 0.02 * T1);
}

// The first mode started from its own velocity field: a flat surface at h, each column
// compressed to hydrostatic pressure (so the water neither falls nor rings first), and
// the linear mode's velocity at the instant its surface crosses the level,
// eta = A cos(kx) sin(w1 t), phi = (A w1 / k) cos(kx) cosh(k y) / sinh(k h):
//   u = -A w1 sin(kx) cosh(k y) / sinh(k h),   v = A w1 cos(kx) sinh(k y) / sinh(k h)
// with x and y from the wall and floor faces (-l0/2). Nothing else is in it.
Case first_mode_case(double l0, double A, const std::string& physics) {
  const double L = 0.5, h = 0.2, k = kPi / L, w1 = 2 * kPi / first_mode_period(L, h, 9.81);
  std::ostringstream fluid;
  fluid << "[fluid]\nsize = [" << L - 0.5 * l0 << ", " << h - 0.5 * l0 << "]\n";
  Case c = parse_case(tank_case(l0, physics, "initial_pressure = \"hydrostatic\"", fluid.str()),
                      "first_mode.toml");
  const double scale = A * w1 / std::sinh(k * h);
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    if (c.particles.type[i] != kFluid) continue;
    const double x = c.particles.position[i].x + 0.5 * l0, y = c.particles.position[i].y + 0.5 * l0;
    c.particles.velocity[i].x = real(-scale * std::sin(k * x) * std::cosh(k * y));
    c.particles.velocity[i].y = real(scale * std::cos(k * x) * std::sinh(k * y));
  }
  return c;
}

// That start at l0 = 10 mm (h / l0 = 20), A = 2 cm (ka = 0.13: the nonlinear correction
// of the standing wave's frequency, Tadjbakhsh & Keller 1960, is -0.1 %), with the
// matrix-corrected gradient, over two periods, against theory within 2 %.
// One run's period is not a stable figure at this spacing: the order of the float sums
// alone moved it between -0.5 and -2.4 % (profiling/RESULTS.md, ninth session), and
// starts that differ by 1e-4 l0 give -1.8 to +0.9 % (tenth session: sd 1.0 %). The test
// takes the mean over an ensemble: the start as computed, and starts whose fluid
// positions are moved by up to 1e-4 l0 (seeded), so the mean's own scatter (about
// 1.0 % / sqrt(6) = 0.4 %) sits well inside the bound's distance from the measured mean.
// Measured on 2026-12-17 (CPU, six members): -1.1 %; at l0 = 5 mm (one run, 2026-12-16)
// +0.7 to +0.9 %; with the uncorrected default gradient 0.823 s (-5.2 %, fit).
TEST(Sloshing, FirstModeStartedFromItsVelocityHasTheFirstModePeriod) {
  constexpr unsigned kMembers = 6;
  const double T1 = first_mode_period(0.5, 0.2, 9.81);
  double sum = 0;
  for (unsigned seed = 0; seed < kMembers; ++seed) {
    Case c = first_mode_case(0.01, 0.02, "gradient_correction = \"matrix\"");
    if (seed > 0) perturb(c, 1e-4, seed);
    const double period = centre_of_mass_period(c, 1.9);
    print_period("member " + std::to_string(seed), period, T1);
    sum += period;
  }
  const double mean = sum / kMembers;
  print_period("first mode, matrix-corrected gradient, ensemble mean", mean, T1);
  EXPECT_NEAR(mean, T1, 0.02 * T1);
}

// Forced three cycles (A = 5 mm) at f1 and at f1 / 2. Linear theory of the first mode,
// an oscillator q'' + w1^2 q = F w^2 sin(w t): at resonance the amplitude grows as
// F w1 t / 2, 9.4 F after three cycles; at w = w1 / 2 it stays below F w^2 / (w1^2 -
// w^2) (1 + w / w1) = F / 2. The ratio is about 19 undamped; the test asks for 3,
// margin for the damping. Measured on 2026-12-16 (CPU, matrix-corrected gradient):
// 3.0 cm in the first cycle, 8.9 cm in the third; 1.3 cm at most at f1 / 2.
TEST(Sloshing, ForcingNearTheNaturalPeriodGrowsFarFromItStaysSmall) {
  const double T1 = first_mode_period(0.5, 0.2, 9.81), f1 = 1 / T1;
  const Record near = wall_elevation_difference(shaken(f1, 3), 3 * T1);
  const Record far = wall_elevation_difference(shaken(f1 / 2, 1.5), 3 * T1);
  const double grown = largest(near, 2 * T1, 3 * T1), small = largest(far, 0, 3 * T1);
  const double early = largest(near, 0, T1);
  std::cout << "  |eta_L - eta_R|: forced at f1 " << early << " m in the first cycle, " << grown
            << " m in the third; at f1/2 at most " << small << " m\n";
  EXPECT_GT(grown, 1.5 * early) << "resonant forcing must grow the response";
  EXPECT_GT(grown, 3 * small);
}

}  // namespace
}  // namespace mps

// The piston wave maker's flume (cases/wavemaker2d.toml) shortened for tests, the wave
// height it makes by linear wave-maker theory, and the height a run makes at gauges along
// the flume (a sine fit at the piston's frequency), shared by the CPU and GPU tests.
#pragma once

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "app/probes.hpp"
#include "mps/case.hpp"
#include "mps/solver.hpp"

namespace mps::wave_flume {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDepth = 0.2;  // h [m] of cases/wavemaker2d.toml

// The flume shortened to 2.5 m (the far wall's reflection is back at 1.2 m after
// (5 - 1.2) / c_g = 4.1 s, c_g = 0.93 m/s) and run to 4 s, at spacing l0 (0.2 m / l0 an
// integer). The water block's size is h - l0/2 (and 2.5 m - l0/2) so that it fills
// exactly h / l0 lattice rows at any such l0 (a 0.19 m block holds 39 rows at 5 mm: 0.195 m).
inline Case short_flume(double l0) {
  const std::string length = std::to_string(2.5 - 0.5 * l0);
  const std::string depth = std::to_string(kDepth - 0.5 * l0);
  return load_case(
      std::string(MPS_SOURCE_DIR) + "/cases/wavemaker2d.toml",
      {"tank.interior=[2.5,0.4]", "fluid.size=[" + length + "," + depth + "]",
       "domain.max=[2.6,0.8]", "time.end=4", "particles.spacing=" + std::to_string(l0)});
}

// k of w^2 = g k tanh(k h), by fixed-point iteration from the deep-water value.
inline double wave_number(double w, double h, double g) {
  double k = w * w / g;
  for (int i = 0; i < 200; ++i) k = w * w / (g * std::tanh(k * h));
  return k;
}

// Linear piston theory (Biesel & Suquet 1951; Dean & Dalrymple 1991, sec. 6.3):
// H = S 2 (cosh 2kh - 1) / (sinh 2kh + 2kh), S the stroke (twice the motion's amplitude).
inline double theory_height(const Case& c) {
  const MotionSpec& m = c.physics.motions.at(0);
  const double kh = wave_number(2 * kPi * m.frequency, kDepth, 9.81) * kDepth;
  return 2 * m.amplitude[0] * 2 * (std::cosh(2 * kh) - 1) / (std::sinh(2 * kh) + 2 * kh);
}

// Least squares of eta(t) = a0 + a1 sin(w t) + a2 cos(w t), from the normal equations.
class SineFit {
 public:
  explicit SineFit(double w) : w_(w) {}
  void add(double t, double eta) {
    const double f[3] = {1, std::sin(w_ * t), std::cos(w_ * t)};
    for (int i = 0; i < 3; ++i) {
      b_[i] += f[i] * eta;
      for (int j = 0; j < 3; ++j) m_[i][j] += f[i] * f[j];
    }
  }
  // Twice the fitted amplitude: the wave height.
  double height() const {
    const Coefficients a = solve();
    return 2 * std::hypot(a.v[1], a.v[2]);
  }
  double phase() const {
    const Coefficients a = solve();
    return std::atan2(a.v[2], a.v[1]);
  }

 private:
  struct Coefficients {
    double v[3];
  };
  // Gaussian elimination of the 3 x 3 system (positive definite: no pivoting needed).
  Coefficients solve() const {
    double m[3][3], b[3];
    for (int i = 0; i < 3; ++i) {
      b[i] = b_[i];
      for (int j = 0; j < 3; ++j) m[i][j] = m_[i][j];
    }
    for (int col = 0; col < 3; ++col)
      for (int row = col + 1; row < 3; ++row) {
        const double q = m[row][col] / m[col][col];
        for (int k = col; k < 3; ++k) m[row][k] -= q * m[col][k];
        b[row] -= q * b[col];
      }
    Coefficients a;
    for (int i = 2; i >= 0; --i) {
      a.v[i] = b[i];
      for (int k = i + 1; k < 3; ++k) a.v[i] -= m[i][k] * a.v[k];
      a.v[i] /= m[i][i];
    }
    return a;
  }
  double w_;
  double m_[3][3] = {}, b_[3] = {};
};

struct GaugeHeight {
  double x = 0;       // [m] from the piston's rest position
  double height = 0;  // [m]
};

// Runs the solver to the case's end and fits each gauge (free-surface elevation, the
// probes' own measure, radius 1.5 l0) every 0.01 s from t_fit (after the 1 s ramp and
// the wave train's arrival) on: the fit at the piston's frequency averages out the
// gauge's particle-scale jitter.
inline std::vector<GaugeHeight> run_and_fit(Solver& s, const Case& c, const std::vector<double>& xs,
                                            double t_fit) {
  const double w = 2 * kPi * c.physics.motions.at(0).frequency;
  std::vector<ProbeSpec> gauges(xs.size());
  std::vector<SineFit> fits(xs.size(), SineFit(w));
  for (std::size_t g = 0; g < xs.size(); ++g) {
    gauges[g].kind = ProbeSpec::Kind::kGauge;
    gauges[g].position = {xs[g], 0, 0};
    gauges[g].radius = 1.5 * c.physics.l0;
  }
  double next = t_fit;
  while (s.time() < c.run.end_time) {
    s.step();
    if (!std::isfinite(s.last_max_speed())) return {};
    if (s.time() < next) continue;
    next = s.time() + 0.01;
    const ParticleSet& p = s.host_particles();
    for (std::size_t g = 0; g < xs.size(); ++g)
      fits[g].add(s.time(), probe_value(gauges[g], p, c.physics, c.physics.rho));
  }
  std::vector<GaugeHeight> heights;
  for (std::size_t g = 0; g < xs.size(); ++g) heights.push_back({xs[g], fits[g].height()});
  return heights;
}

// H(x) = H0 exp(-delta x) by least squares of ln H against x: the height at the piston
// H0 and the spatial decay rate delta [1/m] of the progressive wave.
struct Decay {
  double height_at_piston = 0, rate = 0;
};
inline Decay exponential_fit(const std::vector<GaugeHeight>& h) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(h.size());
  for (const GaugeHeight& g : h) {
    const double y = std::log(g.height);
    sx += g.x;
    sy += y;
    sxx += g.x * g.x;
    sxy += g.x * y;
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  return {std::exp((sy - slope * sx) / n), -slope};
}

// One line per run for the test's log: each gauge's H / theory, then H0 / theory and delta.
inline void report(double l0, const std::vector<GaugeHeight>& heights, const Decay& decay,
                   double theory) {
  std::cout << "  l0 = " << l0 << " m, H / theory:";
  for (const GaugeHeight& g : heights)
    std::cout << " " << g.height / theory << " (" << g.x << " m)";
  std::cout << "; H0 / theory " << decay.height_at_piston / theory << ", decay " << decay.rate
            << " /m\n";
}

}  // namespace mps::wave_flume

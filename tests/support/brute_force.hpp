// The oracle: O(N^2) sums over all pairs, in double precision, with the weights and
// operators written out again from physics.md (not taken from pair_terms.hpp), so a
// broken kernel or operator shows up as a mismatch. Indices are those of the given
// ParticleSet; skipped particles get NaN.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "mps/params.hpp"
#include "mps/particles.hpp"

namespace mps::testing {

using V3 = std::array<double, 3>;

inline double oracle_weight(Scheme s, double r, double re) {
  return s == Scheme::kPFlow ? re / r + r / re - 2 : re / r - 1;
}
inline double oracle_gradient_weight(Scheme s, double r, double re) {
  return s == Scheme::kPFlow ? re / r - r / re : re / r - 1;
}

struct OracleConstants {
  double n0_density = 0, n0_gradient = 0, n0_laplacian = 0;
  double lambda0 = 0;  // [m^2]
};

// Sums over a unit lattice; `gradient` picks the gradient weight.
inline std::array<double, 2> oracle_lattice(int dim, Scheme s, double re, bool gradient) {
  const int reach = static_cast<int>(re) + 1, kz = dim == 3 ? reach : 0;
  double n = 0, r2w = 0;
  for (int i = -reach; i <= reach; ++i)
    for (int j = -reach; j <= reach; ++j)
      for (int k = -kz; k <= kz; ++k) {
        const double r = std::sqrt(double(i * i + j * j + k * k));
        if (r == 0 || r >= re) continue;
        const double w = gradient ? oracle_gradient_weight(s, r, re) : oracle_weight(s, r, re);
        n += w;
        r2w += r * r * w;
      }
  return {n, r2w / n};
}

inline OracleConstants oracle_constants(const PhysicsParams& p) {
  OracleConstants k;
  k.n0_density = oracle_lattice(p.dim, p.scheme, p.re_density, false)[0];
  k.n0_gradient = oracle_lattice(p.dim, p.scheme, p.re_gradient, true)[0];
  const auto lap = oracle_lattice(p.dim, p.scheme, p.re_laplacian, false);
  k.n0_laplacian = lap[0];
  k.lambda0 = lap[1] * p.l0 * p.l0;
  return k;
}

namespace detail {

inline V3 to3(Vec3 v) {
  return {double(v.x), double(v.y), double(v.z)};
}
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Whether j lies within radius re of i. Decided with the squared distance in the
// solver's real type, as the solver does, so that pairs within rounding of re (whose
// weight is ~0 anyway) or of the collision distance are classified alike.
inline bool within(const ParticleSet& p, std::size_t i, std::size_t j, double re) {
  const Vec3 d = p.position[j] - p.position[i];
  const real r2 = norm2(d), re_r = real(re);
  return r2 > real(0) && r2 < re_r * re_r;
}

// Whether j lies so near the radius re of i that the solver's single-precision distance
// may put it on either side (the SIMD passes fuse their products, -ffast-math): within
// 1e-5 of re^2, some hundred times a float's rounding of the squared distance.
inline bool near_radius(const ParticleSet& p, std::size_t i, std::size_t j, double re) {
  const V3 a = to3(p.position[i]), b = to3(p.position[j]);
  const double r2 =
      (b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2]);
  return std::abs(r2 - re * re) <= 1e-5 * re * re;
}

inline bool momentum_neighbour(std::int8_t t) {
  return t == kFluid || t == kWall;
}

// Pair vector r_j - r_i and distance, in double from the stored positions.
inline V3 separation(const ParticleSet& p, std::size_t i, std::size_t j, double& r) {
  const V3 a = to3(p.position[i]), b = to3(p.position[j]);
  const V3 d = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  return d;
}

}  // namespace detail

// Number density of every fluid and wall particle (neighbours: all active types). A
// dummy has none of its own (P = 0): NaN, not compared.
inline std::vector<double> oracle_density(const ParticleSet& p, const PhysicsParams& prm) {
  const double re = prm.re_density * prm.l0;
  std::vector<double> n(p.size(), detail::kNaN);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] == kInactive || p.type[i] == kDummy) continue;
    double sum = 0;
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (p.type[j] == kInactive || !detail::within(p, i, j, re)) continue;
      double r;
      detail::separation(p, i, j, r);
      sum += oracle_weight(prm.scheme, r, re);
    }
    n[i] = sum;
  }
  return n;
}

// Equation of state P = rho c^2 (n - n0) / n0 (0 for dummies; clipped where asked).
inline double oracle_pressure(double n, std::int8_t type, const PhysicsParams& prm,
                              const OracleConstants& k) {
  if (type == kDummy) return 0;
  const double pr = prm.rho * prm.sound_speed * prm.sound_speed * (n - k.n0_density) / k.n0_density;
  return prm.clip_negative_pressure && pr < 0 ? 0 : pr;
}

// 2 d nu / (n0 lambda0) sum_j (u_j - u_i) w, for fluid i over fluid and wall j.
inline std::vector<V3> oracle_viscosity(const ParticleSet& p, const PhysicsParams& prm) {
  const OracleConstants k = oracle_constants(prm);
  const double re = prm.re_laplacian * prm.l0;
  const double coef = 2 * prm.dim * prm.nu / (k.n0_laplacian * k.lambda0);
  std::vector<V3> out(p.size(), {detail::kNaN, detail::kNaN, detail::kNaN});
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    V3 sum{};
    const V3 ui = detail::to3(p.velocity[i]);
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (!detail::momentum_neighbour(p.type[j]) || !detail::within(p, i, j, re)) continue;
      double r;
      detail::separation(p, i, j, r);
      const double w = oracle_weight(prm.scheme, r, re);
      const V3 uj = detail::to3(p.velocity[j]);
      for (int a = 0; a < 3; ++a) sum[a] += w * (uj[a] - ui[a]);
    }
    for (int a = 0; a < 3; ++a) out[i][a] = coef * sum[a];
  }
  return out;
}

// Textbook: min(P_i, P_j over fluid and wall j within the gradient radius); NaN (not
// compared) where a pair within rounding of the radius could change it.
inline std::vector<double> oracle_min_pressure(const ParticleSet& p, const PhysicsParams& prm) {
  const double re = prm.re_gradient * prm.l0;
  std::vector<double> out(p.size(), detail::kNaN);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    double m = p.pressure[i];
    double near_least = detail::kNaN;  // the least pressure within rounding of re
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (!detail::momentum_neighbour(p.type[j])) continue;
      if (detail::near_radius(p, i, j, re))
        near_least = std::isnan(near_least) ? double(p.pressure[j])
                                            : std::min(near_least, double(p.pressure[j]));
      else if (detail::within(p, i, j, re))
        m = std::min(m, double(p.pressure[j]));
    }
    // Where such a pair could lower the least pressure, either answer is the solver's.
    if (!(near_least < m)) out[i] = m;
  }
  return out;
}

namespace detail {

// Solves the dim x dim system m x = b by Gaussian elimination with partial pivoting, in
// place (b becomes x); returns the determinant of m.
inline double eliminate(std::array<std::array<double, 3>, 3> m, V3& b, int dim) {
  double det = 1;
  for (int c = 0; c < dim; ++c) {
    int pivot = c;
    for (int r = c + 1; r < dim; ++r)
      if (std::abs(m[r][c]) > std::abs(m[pivot][c])) pivot = r;
    if (pivot != c) std::swap(m[pivot], m[c]), std::swap(b[pivot], b[c]), det = -det;
    det *= m[c][c];
    if (m[c][c] == 0) return 0;
    for (int r = c + 1; r < dim; ++r) {
      const double f = m[r][c] / m[c][c];
      for (int q = c; q < dim; ++q) m[r][q] -= f * m[c][q];
      b[r] -= f * b[c];
    }
  }
  for (int c = dim - 1; c >= 0; --c) {
    for (int q = c + 1; q < dim; ++q) b[c] -= m[c][q] * b[q];
    b[c] /= m[c][c];
  }
  return det;
}

}  // namespace detail

// -grad P / rho for fluid i over fluid and wall j with the scheme's gradient weight w_grad.
// Sum form: d/n0 sum (P_i + P_j) r w_grad / r^2; minimum form: d/n0 sum (P_j - Pmin_i)
// r w_grad / r^2 (min_pressure indexed like p). With physics.gradient_correction =
// "matrix", the sum is solved with M = d/n0 sum w_grad r (x) r / r^2 first, unless det M <
// (1/4)^dim; NaN (not compared) where det M is within 1e-4 of that threshold, where single
// and double precision may decide differently.
inline std::vector<V3> oracle_gradient(const ParticleSet& p, const PhysicsParams& prm,
                                       const std::vector<double>& min_pressure = {}) {
  const OracleConstants k = oracle_constants(prm);
  const double re = prm.re_gradient * prm.l0;
  const double coef = -prm.dim / (k.n0_gradient * prm.rho);
  const bool sum_form = prm.gradient_form == GradientForm::kSum;
  const bool corrected = prm.gradient_correction == GradientCorrection::kMatrix;
  const double threshold = std::pow(0.25, prm.dim);
  std::vector<V3> out(p.size(), {detail::kNaN, detail::kNaN, detail::kNaN});
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    V3 sum{};
    std::array<std::array<double, 3>, 3> m{};
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (!detail::momentum_neighbour(p.type[j]) || !detail::within(p, i, j, re)) continue;
      double r;
      const V3 d = detail::separation(p, i, j, r);
      const double dp = sum_form ? double(p.pressure[i]) + p.pressure[j]
                                 : double(p.pressure[j]) - min_pressure[i];
      const double g = oracle_gradient_weight(prm.scheme, r, re) / (r * r);
      for (int a = 0; a < 3; ++a) sum[a] += dp * g * d[a];
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) m[a][c] += prm.dim / k.n0_gradient * g * d[a] * d[c];
    }
    if (corrected) {
      V3 x = sum;
      const double det = detail::eliminate(m, x, prm.dim);
      if (std::abs(det - threshold) < 1e-4 * threshold) continue;
      if (det >= threshold) sum = x;
    }
    for (int a = 0; a < 3; ++a) out[i][a] = coef * sum[a];
  }
  return out;
}

// Textbook collision, Jacobi style: the velocity of fluid i after colliding with the
// approaching fluid and wall particles closer than collision_distance (equal masses);
// NaN (not compared) where an approaching pair lies within rounding of that distance.
inline std::vector<V3> oracle_collision(const ParticleSet& p, const PhysicsParams& prm) {
  const double dist = prm.collision_distance * prm.l0;
  std::vector<V3> out(p.size(), {detail::kNaN, detail::kNaN, detail::kNaN});
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    const V3 ui = detail::to3(p.velocity[i]);
    V3 u = ui;
    bool ambiguous = false;  // an approaching pair within rounding of the distance
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (!detail::momentum_neighbour(p.type[j])) continue;
      const bool in = detail::within(p, i, j, dist);
      const bool near = detail::near_radius(p, i, j, dist);
      if (!in && !near) continue;
      double r;
      const V3 d = detail::separation(p, i, j, r);
      const V3 uj = detail::to3(p.velocity[j]);
      const double f = (ui[0] - uj[0]) * d[0] + (ui[1] - uj[1]) * d[1] + (ui[2] - uj[2]) * d[2];
      if (f <= 0) continue;
      ambiguous = ambiguous || near;
      if (!in) continue;
      const double c = f * (1 + prm.restitution) * 0.5 / (r * r);
      for (int a = 0; a < 3; ++a) u[a] -= c * d[a];
    }
    if (!ambiguous) out[i] = u;
  }
  return out;
}

// Particle shifting (physics.md section 10) for fluid i over every active j, its number
// density n_i given (NaN where not computed): dr = -C_s l0^2 (d / n0) sum r_ij w_grad / r^2
// (gradient radius); where n_i < 0.97 n0_density, less its component along
// m = sum r_ij w (density weight and radius); at most limit l0 long.
inline std::vector<V3> oracle_shift(const ParticleSet& p, const PhysicsParams& prm,
                                    const std::vector<double>& n) {
  const OracleConstants k = oracle_constants(prm);
  const double re_g = prm.re_gradient * prm.l0, re_n = prm.re_density * prm.l0;
  const double coef = -prm.shifting_coefficient * prm.l0 * prm.l0 * prm.dim / k.n0_gradient;
  const double limit = prm.shifting_limit * prm.l0;
  std::vector<V3> out(p.size(), {detail::kNaN, detail::kNaN, detail::kNaN});
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    V3 grad{}, m{};
    for (std::size_t j = 0; j < p.size(); ++j) {
      if (p.type[j] == kInactive) continue;
      double r;
      const V3 d = detail::separation(p, i, j, r);
      const double fg = detail::within(p, i, j, re_g)
                            ? oracle_gradient_weight(prm.scheme, r, re_g) / (r * r)
                            : 0.0;
      const double fn = detail::within(p, i, j, re_n) ? oracle_weight(prm.scheme, r, re_n) : 0.0;
      for (int a = 0; a < 3; ++a) grad[a] += fg * d[a], m[a] += fn * d[a];
    }
    V3 dr{coef * grad[0], coef * grad[1], coef * grad[2]};
    if (n[i] < 0.97 * k.n0_density) {
      const double m2 = m[0] * m[0] + m[1] * m[1] + m[2] * m[2];
      const double along = m2 > 0 ? (dr[0] * m[0] + dr[1] * m[1] + dr[2] * m[2]) / m2 : 0.0;
      for (int a = 0; a < 3; ++a) dr[a] = m2 > 0 ? dr[a] - along * m[a] : 0.0;
    }
    const double len = std::sqrt(dr[0] * dr[0] + dr[1] * dr[1] + dr[2] * dr[2]);
    const double scale = len > limit ? limit / len : 1.0;
    for (int a = 0; a < 3; ++a) out[i][a] = scale * dr[a];
  }
  return out;
}

}  // namespace mps::testing

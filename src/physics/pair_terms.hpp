// The physics of every neighbour stage, written once for the CPU and GPU paths.
//
// A pair term T describes one stage "for each particle i, sum over neighbours j":
//   T::Self / T::Other   what the stage reads of i and of a neighbour j (Other is what
//                        a GPU block stages in shared memory);
//   T::Acc               the per-particle accumulator;
//   applies(i)           whether particle i takes part;
//   self(i), other(j)    loads;  add(acc, s, o)  one pair;  finish(i, s, acc)  store.
// add() skips pairs outside the radius and the particle itself (r = 0), so engines
// need not compare indices.
#pragma once

#include <cmath>

#include "mps/params.hpp"
#include "mps/real.hpp"
#include "mps/stage_constants.hpp"
#include "physics/particle_view.hpp"

namespace mps {

MPS_HD real root(real x) {
#if defined(__CUDA_ARCH__)
  return sqrt(x);
#else
  return std::sqrt(x);
#endif
}

// A pair's distance and its inverse from the squared distance, by one reciprocal square
// root: on the GPU one MUFU instruction (within 2 ulp), in place of the IEEE square root
// and division each weight took (about 20 instructions and two branches a pair, most of a
// pass's arithmetic); on the CPU the correctly rounded 1 / sqrt.
struct Distance {
  real r, inv_r;
};
MPS_HD Distance distance_of(real r2) {
#if defined(__CUDA_ARCH__)
  const real inv_r = rsqrt(r2);
#else
  const real inv_r = real(1) / std::sqrt(r2);
#endif
  return {r2 * inv_r, inv_r};
}

// Accumulators combine when an engine splits one particle's sum over several lanes.
struct MinAcc {
  real value = real(3.0e38);
};
// A weighted mean's two sums (wall pressure, smoothed output pressure).
struct WeightedMeanAcc {
  real weight = 0, weighted = 0;
};
MPS_HD void combine(WeightedMeanAcc& a, WeightedMeanAcc b) {
  a.weight += b.weight;
  a.weighted += b.weighted;
}
MPS_HD void combine(real& a, real b) {
  a += b;
}
MPS_HD void combine(Vec3& a, Vec3 b) {
  a += b;
}
MPS_HD void combine(MinAcc& a, MinAcc b) {
  if (b.value < a.value) a.value = b.value;
}
// Particle shifting's two sums: the concentration gradient's and the surface normal's.
struct ShiftAcc {
  Vec3 gradient, normal;
};
MPS_HD void combine(ShiftAcc& a, ShiftAcc b) {
  a.gradient += b.gradient;
  a.normal += b.normal;
}
// The number density's sum and the collision's velocity change, from one walk.
struct DensityCollisionAcc {
  real density = 0;
  Vec3 collision;
};
MPS_HD void combine(DensityCollisionAcc& a, DensityCollisionAcc b) {
  a.density += b.density;
  a.collision += b.collision;
}
// A symmetric 3x3 matrix as two vectors, its diagonal (xx, yy, zz) and its off-diagonal
// (xy, xz, yz), so that engines combine it as they combine vectors.
struct SymMat3 {
  Vec3 diagonal, off_diagonal;
};
MPS_HD void combine(SymMat3& a, SymMat3 b) {
  a.diagonal += b.diagonal;
  a.off_diagonal += b.off_diagonal;
}
// The corrected pressure gradient's two sums over the same pairs: the form's sum and the
// neighbours' second moment sum_j w r_ij (x) r_ij / r^2 (docs/physics.md section 11).
struct CorrectedGradientAcc {
  Vec3 gradient;
  SymMat3 moment;
};
MPS_HD void combine(CorrectedGradientAcc& a, CorrectedGradientAcc b) {
  combine(a.gradient, b.gradient);
  combine(a.moment, b.moment);
}

// ---- weights -------------------------------------------------------------------------
// The forms every weight W has besides its (r, 1/r) density and gradient: of a distance r
// (lattice sums, wall forces, tests) and of a pair's Distance (the pair loops); and the
// Laplacian's weight, the density's in both schemes.
template <class W>
struct WeightForms {
  template <class T>
  MPS_HD static T laplacian(T r, T inv_r, T re) {
    return W::density(r, inv_r, re);
  }
  template <class T>
  MPS_HD static T density(T r, T re) {
    return W::density(r, T(1) / r, re);
  }
  template <class T>
  MPS_HD static T gradient(T r, T re) {
    return W::gradient(r, T(1) / r, re);
  }
  template <class T>
  MPS_HD static T laplacian(T r, T re) {
    return W::laplacian(r, T(1) / r, re);
  }
  MPS_HD static real density(Distance d, real re) { return W::density(d.r, d.inv_r, re); }
  MPS_HD static real gradient(Distance d, real re) { return W::gradient(d.r, d.inv_r, re); }
  MPS_HD static real laplacian(Distance d, real re) { return W::laplacian(d.r, d.inv_r, re); }
};
struct PFlowWeights : WeightForms<PFlowWeights> {
  // re/r + r/re - 2 = (re - r)^2 / (re r): without the sum's cancellation near re.
  template <class T>
  MPS_HD static T density(T r, T inv_r, T re) {
    const T e = re - r;
    return e * e * inv_r * (T(1) / re);
  }
  // re/r - r/re = (re - r)(re + r) / (re r).
  template <class T>
  MPS_HD static T gradient(T r, T inv_r, T re) {
    return (re - r) * (re + r) * inv_r * (T(1) / re);
  }
  using WeightForms<PFlowWeights>::density;
  using WeightForms<PFlowWeights>::gradient;
};

// Koshizuka's textbook weight, one kernel for every operator.
struct TextbookWeights : WeightForms<TextbookWeights> {
  template <class T>
  MPS_HD static T density(T, T inv_r, T re) {
    return re * inv_r - T(1);
  }
  template <class T>
  MPS_HD static T gradient(T r, T inv_r, T re) {
    return density(r, inv_r, re);
  }
  using WeightForms<TextbookWeights>::density;
  using WeightForms<TextbookWeights>::gradient;
};

// A particle's position and type: on the GPU from the packed record (one 16-byte load),
// on the CPU from the separate arrays.
struct Point {
  Vec3 r;
  std::int8_t type;
};
MPS_HD Point point_of(const ParticleView& p, int j) {
#if defined(__CUDA_ARCH__)
  const Vec4 v = p.pos4[j];
  return {{v.x, v.y, v.z}, static_cast<std::int8_t>(v.w)};
#else
  return {p.pos[j], p.type[j]};
#endif
}

MPS_HD bool is_fluid(std::int8_t t) {
  return t == kFluid;
}
MPS_HD bool is_active(std::int8_t t) {
  return t != kInactive;
}
// Particles that carry velocity and pressure into the momentum stages.
MPS_HD bool is_momentum_neighbour(std::int8_t t) {
  return t == kFluid || t == kWall;
}

// Particles whose pressure enters the gradient and the minimum pressure: dummies too
// when the wall pressure is extrapolated (they then carry one; physics.md section 3).
MPS_HD bool is_pressure_neighbour(std::int8_t t, const StageConstants& k) {
  return is_momentum_neighbour(t) || (t == kDummy && k.wall_extrapolation);
}

// Particles with a number density and a pressure of their own: dummies only count in
// their neighbours' sums and carry P = 0 (or an extrapolated pressure), so none of their
// own is summed (a third of the dam break's particles).
MPS_HD bool has_own_density(std::int8_t t) {
  return t == kFluid || t == kWall;
}

// Particles some stage sums over neighbours for, so those a neighbour list serves: fluid
// and walls; dummies where their pressure is extrapolated from the fluid or the
// continuity model advances their density.
MPS_HD bool needs_neighbours(std::int8_t t, const StageConstants& k) {
  return has_own_density(t) || (t == kDummy && (k.wall_extrapolation || k.continuity));
}

// Equation of state: P = c^2 rho (n - n0) / n0, clipped at zero where asked.
MPS_HD real pressure_from_density(real n, const StageConstants& k) {
  real p = k.c * k.c * k.rho * (n - k.n0_density) / k.n0_density;
  return (k.clip_negative_pressure && p < real(0)) ? real(0) : p;
}

// ---- the momentum stages' pair formulas, shared by the terms below and the CPU's SIMD
// passes (src/cpu/momentum_simd.cpp), which evaluate them for every candidate and keep
// the value only where the term's own test lets the pair count. The tests are written
// as the terms' early returns are, so that a NaN distance is treated alike.
// A pair within the radius, the particle itself (r = 0) excluded.
MPS_HD bool pair_within(real r2, real re) {
  return !(r2 == real(0) || r2 >= re * re);
}
// w(r) / r^2, the gradient's factor of the offset d.
template <class W>
MPS_HD real gradient_weight(real r2, real re) {
  const Distance d = distance_of(r2);
  return W::gradient(d, re) * (d.inv_r * d.inv_r);
}
// The sum form's factor of d: (P_i + P_j) w(r) / r^2.
template <class W>
MPS_HD real sum_gradient_factor(real p_i, real p_j, real r2, real re) {
  return (p_i + p_j) * gradient_weight<W>(r2, re);
}
// Collision: the velocity change's factor of d for an approach speed times r.
MPS_HD real collision_factor(real approach, real r2, const StageConstants& k) {
  // m_j / (m_i + m_j) = 1/2 for equal masses
  return -approach * (real(1) + k.restitution) * real(0.5) / r2;
}

// ---- Proc 3: number density (+ pressure, fused: P_i depends only on n_i) --------------
// One pair's weight, zero outside the radius, for the particle itself and for inactive
// neighbours; branch-free so that the CPU's SIMD loop vectorises it.
template <class W>
MPS_HD real density_pair(real r2, bool neighbour_active, real re) {
  const bool inside = r2 > real(0) && r2 < re * re && neighbour_active;
  return inside ? W::density(distance_of(r2), re) : real(0);
}

template <class W>
struct NumberDensityTerm {
  ParticleView p;
  StageConstants k;
  struct Self {
    Vec3 r;
    std::int8_t type;
  };
  struct Other {
    Vec3 r;
    std::int8_t type;
  };
  using Acc = real;

  MPS_HD bool applies(int i) const { return has_own_density(p.type[i]); }
  MPS_HD Self self(int i) const { return {p.pos[i], p.type[i]}; }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, q.type};
  }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    acc += density_pair<W>(norm2(o.r - s.r), is_active(o.type), k.re_density);
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const {
    p.number_density[i] = acc;
    p.pressure[i] = pressure_from_density(acc, k);
  }
};

// ---- what the momentum stages read ---------------------------------------------------
// Terms over fluid particles whose neighbours carry a velocity (viscosity, collision) or
// a pressure (gradients, minimum pressure): the loads, written once.
struct VelocityTermBase {
  ParticleView p;
  StageConstants k;
  static constexpr bool kFluidOnly = true;  // applies() is is_fluid
  struct Self {
    Vec3 r, u;
  };
  struct Other {
    Vec3 r, u;
    std::int8_t type;
  };
  MPS_HD bool applies(int i) const { return is_fluid(p.type[i]); }
  MPS_HD Self self(int i) const { return {p.pos[i], p.vel[i]}; }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, p.vel[j], q.type};
  }
};

struct PressureTermBase {
  ParticleView p;
  StageConstants k;
  static constexpr bool kFluidOnly = true;  // applies() is is_fluid
  static constexpr bool kReadsLeastPressure = false;
  struct Self {
    Vec3 r;
    real pressure;
  };
  struct Other {
    Vec3 r;
    real pressure;
    std::int8_t type;
  };
  MPS_HD bool applies(int i) const { return is_fluid(p.type[i]); }
  MPS_HD Self self(int i) const { return {p.pos[i], p.pressure[i]}; }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, p.pressure[j], q.type};
  }
};

// ---- Proc 1: viscosity Laplacian, result in accel ------------------------------------
template <class W>
struct ViscosityTerm : VelocityTermBase {
  using Acc = Vec3;
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    real r2 = norm2(o.r - s.r);
    if (!pair_within(r2, k.re_laplacian) || !is_momentum_neighbour(o.type)) return;
    acc += W::laplacian(distance_of(r2), k.re_laplacian) * (o.u - s.u);
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const {
    p.accel[i] = (k.nu * real(2 * k.dim) / (k.lambda0 * k.n0_laplacian)) * acc;
  }
};

// ---- Proc 4: the pressure gradient, accel = -grad P / rho ------------------------------
// Two forms (GradientForm, docs/physics.md section 5), each over the weights W of a
// scheme: the paper's sum (P_i + P_j) and the textbook's minimum (P_j - min P around i).
// Both are exact for a linear field on the lattice with n0_gradient, the sum of W's
// gradient weight. Each form names its pair's pressure (pressure_term) for the corrected
// gradient below, which sums it over the same pairs.
MPS_HD bool counts_in_gradient(real r2, std::int8_t type, const StageConstants& k) {
  return pair_within(r2, k.re_gradient) && is_pressure_neighbour(type, k);
}
// accel = -(d / n0) sum / rho.
MPS_HD Vec3 pressure_accel(Vec3 sum, const StageConstants& k) {
  return (-real(k.dim) / (k.n0_gradient * k.rho)) * sum;
}

template <class W>
struct SumGradientTerm : PressureTermBase {
  using Weights = W;
  using Acc = Vec3;
  MPS_HD real pressure_term(const Self& s, const Other& o) const { return s.pressure + o.pressure; }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    Vec3 d = o.r - s.r;
    real r2 = norm2(d);
    if (!counts_in_gradient(r2, o.type, k)) return;
    acc += sum_gradient_factor<W>(s.pressure, o.pressure, r2, k.re_gradient) * d;
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const { p.accel[i] = pressure_accel(acc, k); }
};

// The minimum pressure among the neighbours (and itself): the minimum form's reference.
struct MinPressureTerm : PressureTermBase {
  using Acc = MinAcc;
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    real r2 = norm2(o.r - s.r);
    if (r2 >= k.re_gradient * k.re_gradient || !is_pressure_neighbour(o.type, k)) return;
    if (o.pressure < acc.value) acc.value = o.pressure;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    p.min_pressure[i] = acc.value < s.pressure ? acc.value : s.pressure;
  }
};

// The minimum form: MinPressureTerm's least pressure first (its own stage), then
// sum_j (P_j - Phat_i) w r_ij / r^2. (Finding Phat_i inside this pass, as
// sum (P_j - P_i) w r / r^2 + (P_i - Phat_i) sum w r / r^2, loses the digits of close pairs
// to cancellation: 5x the test tolerance on crowded random particles.)
template <class W>
struct MinimumGradientTerm : PressureTermBase {
  using Weights = W;
  using Acc = Vec3;
  static constexpr bool kReadsLeastPressure = true;  // MinPressureTerm's, in min_pressure
  // The particle's own pressure in this sum is its neighbourhood's minimum.
  MPS_HD Self self(int i) const { return {p.pos[i], p.min_pressure[i]}; }
  MPS_HD real pressure_term(const Self& s, const Other& o) const { return o.pressure - s.pressure; }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    Vec3 d = o.r - s.r;
    real r2 = norm2(d);
    if (!counts_in_gradient(r2, o.type, k)) return;
    acc += (pressure_term(s, o) * gradient_weight<W>(r2, k.re_gradient)) * d;
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const { p.accel[i] = pressure_accel(acc, k); }
};

// The minimum form in one walk (EngineEntry::least_pressure_running): sum_j (P_j - m) g r_ij
// with m the least pressure met so far, moved to each lower m' as it is met by adding
// (m - m') sum_j g r_ij over the pairs before, and at the end to Phat_i (the particle's own
// pressure may be lower still). Each pair's part so ends as (P_j - Phat_i) g r_ij made of
// shares of one sign, none larger than it: the sum is as well conditioned as the two walks'
// (a fixed reference such as P_i is not, see above). Lanes that walk parts of the list
// combine by moving both sums to the lower of their two least pressures.
struct RunningMinimumAcc {
  Vec3 sum;     // sum_j (P_j - least) g r_ij over the pairs so far
  Vec3 moment;  // sum_j g r_ij over the same pairs
  real least = MinAcc{}.value;
};
MPS_HD void lower_reference(RunningMinimumAcc& a, real lower) {
  a.sum += (a.least - lower) * a.moment;  // no pair yet: moment 0, least finite
  a.least = lower;
}
MPS_HD void combine(RunningMinimumAcc& a, RunningMinimumAcc b) {
  if (b.least < a.least)
    lower_reference(a, b.least);
  else
    lower_reference(b, a.least);
  a.sum += b.sum;
  a.moment += b.moment;
}
template <class W>
struct RunningMinimumGradientTerm : MinimumGradientTerm<W> {
  using Base = MinimumGradientTerm<W>;
  using Acc = RunningMinimumAcc;
  using typename Base::Other;
  using typename Base::Self;
  static constexpr bool kReadsLeastPressure = false;
  MPS_HD Self self(int i) const { return {this->p.pos[i], this->p.pressure[i]}; }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = o.r - s.r;
    const real r2 = norm2(d);
    // MinPressureTerm's pairs for the least pressure, counts_in_gradient's for the sums
    if (r2 >= this->k.re_gradient * this->k.re_gradient || !is_pressure_neighbour(o.type, this->k))
      return;
    if (o.pressure < acc.least) lower_reference(acc, o.pressure);
    if (r2 == real(0)) return;
    const real g = gradient_weight<W>(r2, this->k.re_gradient);
    acc.sum += ((o.pressure - acc.least) * g) * d;
    acc.moment += g * d;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    if (s.pressure < acc.least) lower_reference(acc, s.pressure);
    this->p.accel[i] = pressure_accel(acc.sum, this->k);
  }
};
template <class T>
struct running_minimum_of {  // the one-walk form of a minimum form term (void: none)
  using type = void;
};
template <class W>
struct running_minimum_of<MinimumGradientTerm<W>> {
  using type = RunningMinimumGradientTerm<W>;
};

// The schemes' own forms.
using PFlowGradientTerm = SumGradientTerm<PFlowWeights>;
using TextbookGradientTerm = MinimumGradientTerm<TextbookWeights>;

// ---- the corrective matrix (physics.gradient_correction = "matrix", physics.md section 11)
// <grad P>_i = M_i^-1 (d / n0) sum_j P_ij r_ij w / r^2 with M_i = (d / n0) sum_j w r_ij (x)
// r_ij / r^2 (Khayyer & Gotoh 2011): M_i is 1 on the full lattice and makes the P_j - P_i
// part of a pair exact for a linear field on any arrangement (the forms' own part, P_i -
// P'_i times the first moment, stays). Since (d / n0) cancels, the corrected sum is
// M_i^-1 times the form's sum, and accel follows as for the form.

// One pair's share g d (x) d of the second moment, g = w / r^2.
MPS_HD void add_outer(SymMat3& m, real g, Vec3 d) {
  m.diagonal += g * Vec3{d.x * d.x, d.y * d.y, d.z * d.z};
  m.off_diagonal += g * Vec3{d.x * d.y, d.x * d.z, d.y * d.z};
}

// Below this determinant of M, (1/4)^dim, the geometric mean of M's eigenvalues is under
// 1/4 (1 on the full lattice; at a flat surface 0.62-0.65 in 2D, 0.65-0.70 in 3D; in a
// corner 0.37-0.42 in 2D, 0.26-0.34 in 3D, re = 2.1-3.1 l0): the matrix would scale the
// gradient up more than 4x, built from too few neighbours, or from neighbours along a line,
// to be trusted.
MPS_HD real min_moment_determinant(int dim) {
  return dim == 3 ? real(1.0 / 64) : real(1.0 / 16);
}

// x = M^-1 b by cofactors, or b itself where M is near-singular (or not finite).
MPS_HD Vec3 solve_moment_2d(Vec3 m, Vec3 o, Vec3 b) {
  const real det = m.x * m.y - o.x * o.x;
  if (!(det >= min_moment_determinant(2))) return b;
  return {(m.y * b.x - o.x * b.y) / det, (m.x * b.y - o.x * b.x) / det, b.z};
}
MPS_HD Vec3 solve_moment_3d(Vec3 m, Vec3 o, Vec3 b) {
  // M = [m.x o.x o.y; o.x m.y o.z; o.y o.z m.z], symmetric: so are its cofactors.
  const real c00 = m.y * m.z - o.z * o.z, c01 = o.y * o.z - o.x * m.z, c02 = o.x * o.z - m.y * o.y;
  const real c11 = m.x * m.z - o.y * o.y, c12 = o.x * o.y - m.x * o.z, c22 = m.x * m.y - o.x * o.x;
  const real det = m.x * c00 + o.x * c01 + o.y * c02;
  if (!(det >= min_moment_determinant(3))) return b;
  return {(c00 * b.x + c01 * b.y + c02 * b.z) / det, (c01 * b.x + c11 * b.y + c12 * b.z) / det,
          (c02 * b.x + c12 * b.y + c22 * b.z) / det};
}
MPS_HD Vec3 corrected_sum(const CorrectedGradientAcc& acc, const StageConstants& k) {
  const real scale = real(k.dim) / k.n0_gradient;
  const Vec3 m = scale * acc.moment.diagonal, o = scale * acc.moment.off_diagonal;
  return k.dim == 3 ? solve_moment_3d(m, o, acc.gradient) : solve_moment_2d(m, o, acc.gradient);
}

// A gradient form with the matrix: the same pairs, both sums in one pass, solved at the
// end (no extra pass, no per-particle field).
template <class Form>
struct CorrectedGradientTerm : Form {
  using Acc = CorrectedGradientAcc;
  using typename Form::Other;
  using typename Form::Self;
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = o.r - s.r;
    const real r2 = norm2(d);
    if (!counts_in_gradient(r2, o.type, this->k)) return;
    const real g = gradient_weight<typename Form::Weights>(r2, this->k.re_gradient);
    acc.gradient += (this->pressure_term(s, o) * g) * d;
    add_outer(acc.moment, g, d);
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const {
    this->p.accel[i] = pressure_accel(corrected_sum(acc, this->k), this->k);
  }
};

// Calls f with the uncorrected gradient term of a scheme's weights and a form.
template <class F>
void with_gradient_form(Scheme scheme, GradientForm form, const ParticleView& p,
                        const StageConstants& k, F&& f) {
  const bool pflow = scheme == Scheme::kPFlow;
  if (form == GradientForm::kSum) {
    if (pflow) return f(SumGradientTerm<PFlowWeights>{p, k});
    return f(SumGradientTerm<TextbookWeights>{p, k});
  }
  if (pflow) return f(MinimumGradientTerm<PFlowWeights>{p, k});
  return f(MinimumGradientTerm<TextbookWeights>{p, k});
}
// Calls f with the gradient term of a scheme's weights, a form and a correction: the one
// dispatch every backend uses.
template <class F>
void with_gradient_term(Scheme scheme, GradientForm form, GradientCorrection correction,
                        const ParticleView& p, const StageConstants& k, F&& f) {
  with_gradient_form(scheme, form, p, k, [&](auto term) {
    if (correction == GradientCorrection::kMatrix)
      return f(CorrectedGradientTerm<decltype(term)>{term});
    return f(term);
  });
}

// ---- textbook: collision of approaching pairs closer than collision_distance ----------
// Jacobi style: every new velocity from the old ones; the result (the velocity after
// collision) goes to accel and is applied by the caller. Equal masses for all types.
struct CollisionTerm : VelocityTermBase {
  using Acc = Vec3;  // velocity change
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    Vec3 d = o.r - s.r;
    real r2 = norm2(d);
    if (!pair_within(r2, k.collision_distance) || !is_momentum_neighbour(o.type)) return;
    real approach = dot(s.u - o.u, d);
    if (approach <= real(0)) return;
    acc += collision_factor(approach, r2, k) * d;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const { p.accel[i] = s.u + acc; }
};

// ---- the number density and the collision in one walk ----------------------------------
// Both read the predicted positions, neither what the other writes (n and P; the velocity
// after collision, in accel): one walk of a particle's neighbours serves both, the
// collision's pairs as CollisionTerm's, each neighbour's velocity loaded only for a pair
// closer than the collision distance. The velocity after collision stays in accel for the
// gradient pass to take (ThenCollided), since the neighbours' are read until the pass ends.
template <class W>
struct DensityAndCollisionTerm {
  ParticleView p;
  StageConstants k;
  // The particle's own velocity is loaded only for a close pair, and a neighbour's type
  // shares a word with its index (index * 4 + type + 1): the walk's registers stay near
  // the density pass's.
  struct Self {
    Vec3 r;
    std::int8_t type;
    int i;
  };
  struct Other {
    Vec3 r;
    int index_type;
    MPS_HD std::int8_t type() const { return std::int8_t((index_type & 3) - 1); }
    MPS_HD int index() const { return index_type >> 2; }
  };
  using Acc = DensityCollisionAcc;

  MPS_HD bool applies(int i) const { return has_own_density(p.type[i]); }
  MPS_HD Self self(int i) const { return {p.pos[i], p.type[i], i}; }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, j * 4 + (q.type + 1)};
  }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = o.r - s.r;
    const real r2 = norm2(d);
    const std::int8_t type = o.type();
    acc.density += density_pair<W>(r2, is_active(type), k.re_density);
    if (!is_fluid(s.type) || !pair_within(r2, k.collision_distance) || !is_momentum_neighbour(type))
      return;
    const real approach = dot(p.vel[s.i] - p.vel[o.index()], d);
    if (approach <= real(0)) return;
    acc.collision += collision_factor(approach, r2, k) * d;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    NumberDensityTerm<W>{p, k}.finish(i, {s.r, s.type}, acc.density);
    if (is_fluid(s.type)) p.accel[i] = p.vel[i] + acc.collision;
  }
};

// A term that first takes a fluid particle's velocity after collision from accel into its
// velocity (apply_collision), for a pass that reads no velocity and no accel but its own
// particle's before it writes it (the density pass, the gradient pass).
template <class Term>
struct ThenCollided : Term {
  MPS_HD void finish(int i, const typename Term::Self& s, typename Term::Acc acc) const {
    if (is_fluid(this->p.type[i])) this->p.vel[i] = this->p.accel[i];
    Term::finish(i, s, acc);
  }
};

// ---- particle shifting (physics.shifting = "fickian", docs/physics.md section 10) -------
// The Fickian shift dr_i = -D grad C_i of Lind et al. (2012) with D = C_s l0^2 and the MPS
// gradient of the concentration, grad C_i = (d / n0) sum_j r_ij w(r) / r^2 over every
// active neighbour (walls and dummies too, so fluid is kept off the walls as off fluid).
MPS_HD Vec3 fickian_shift(Vec3 gradient_sum, const StageConstants& k) {
  return (-k.shift_diffusion * real(k.dim) / k.n0_gradient) * gradient_sum;
}
// At the free surface the shift keeps only its part along the surface: its component
// along the normal would carry the particle out of the fluid (Lind et al. 2012).
MPS_HD Vec3 tangential_part(Vec3 shift, Vec3 normal) {
  const real n2 = norm2(normal);
  if (n2 == real(0)) return Vec3{};  // no neighbour, no surface to move along
  return shift - (dot(shift, normal) / n2) * normal;
}
// At most `limit` per step, in the shift's own direction.
MPS_HD Vec3 limited(Vec3 shift, real limit) {
  const real s2 = norm2(shift);
  return s2 > limit * limit ? (limit / root(s2)) * shift : shift;
}

// The shift of each fluid particle into accel (applied by apply_shift). A particle is on
// the free surface where n_i < beta n0 (its number density from this step's density
// stage); its normal is the direction of sum_j r_ij w(r) with the density weight (the
// offset of its neighbours' weighted centre, which a shift along the surface hardly turns).
template <class W>
struct ParticleShiftTerm {
  ParticleView p;
  StageConstants k;
  struct Self {
    Vec3 r;
    bool surface;
  };
  struct Other {
    Vec3 r;
    std::int8_t type;
  };
  using Acc = ShiftAcc;

  MPS_HD bool applies(int i) const { return is_fluid(p.type[i]); }
  MPS_HD Self self(int i) const { return {p.pos[i], p.number_density[i] < k.surface_density}; }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, q.type};
  }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = o.r - s.r;
    const real r2 = norm2(d);
    if (!is_active(o.type)) return;
    if (pair_within(r2, k.re_gradient)) acc.gradient += gradient_weight<W>(r2, k.re_gradient) * d;
    if (pair_within(r2, k.re_density)) acc.normal += W::density(distance_of(r2), k.re_density) * d;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    Vec3 shift = fickian_shift(acc.gradient, k);
    if (s.surface) shift = tangential_part(shift, acc.normal);
    p.accel[i] = limited(shift, k.shift_limit);
  }
};

}  // namespace mps

#include "cpu/momentum_simd.hpp"

#include "cpu/near_rows.hpp"

#include <algorithm>

namespace mps {
namespace {

// The velocity passes' SoA: fluid and wall particles count; the values are the velocity.
void fill_velocity_soa(const ParticleView& p, CandidateSoa& s) {
  fill_soa(
      p, s, 3, [&](int i) { return is_momentum_neighbour(p.type[i]); },
      [&](int i, CandidateSoa& o) {
        o.a[i] = p.vel[i].x;
        o.b[i] = p.vel[i].y;
        o.c[i] = p.vel[i].z;
      });
}

// For every particle the term applies to, acc = sum(i, staged rows), then the term's own
// finish(i, self(i), acc); buckets over the OpenMP threads.
// The pressure passes' SoA: the particles whose pressure enters the sums; the value is
// the pressure.
void fill_pressure_soa(const ParticleView& p, const StageConstants& k, CandidateSoa& s) {
  fill_soa(
      p, s, 1, [&](int i) { return is_pressure_neighbour(p.type[i], k); },
      [&](int i, CandidateSoa& o) { o.a[i] = p.pressure[i]; });
}

template <class Term, class Sum>
void for_each_target(const Term& term, const BucketView& g, const CandidateSoa& s, int num_values,
                     Sum sum) {
#pragma omp parallel
  {
    Staged staged;
#pragma omp for schedule(runtime)
    for (int b = 0; b < g.num_buckets; ++b) {
      const Bucket& target = g.buckets[b];
      if (target.count == 0) continue;
      bool any = false;
      for (int i = target.first; i < target.first + target.count && !any; ++i)
        any = term.applies(i);
      if (!any) continue;  // walls and dummies only: nothing to stage
      stage_bucket(g, target, s, num_values, staged);
      for (int i = target.first; i < target.first + target.count; ++i) {
        if (!term.applies(i)) continue;
        const auto self = term.self(i);
        term.finish(i, self, sum(i, self, staged));
      }
    }
  }
}

template <class W>
void viscosity_rows(const ParticleView& p, const StageConstants& k, const BucketView& g,
                    CandidateSoa& s) {
  fill_velocity_soa(p, s);
  const ViscosityTerm<W> term{{p, k}};
  const real re = k.re_laplacian;
  for_each_target(term, g, s, 3, [&](int i, const auto& self, const Staged& c) {
    const real xi = s.x[i], yi = s.y[i], zi = s.z[i];
    const real ui = self.u.x, vi = self.u.y, wi = self.u.z;
    const real *x = c.x.data(), *y = c.y.data(), *z = c.z.data();
    const real *u = c.a.data(), *v = c.b.data(), *w = c.c.data();
    const unsigned char* counts = c.counts.data();
    real ax = 0, ay = 0, az = 0;
    const int m = c.size();
#pragma omp simd reduction(+ : ax, ay, az)
    for (int j = 0; j < m; ++j) {
      const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
      const real r2 = dx * dx + dy * dy + dz * dz;
      const real lw = W::laplacian(distance_of(r2), re);
      const real f = pair_within(r2, re) && counts[j] != 0 ? lw : real(0);
      ax += f * (u[j] - ui);
      ay += f * (v[j] - vi);
      az += f * (w[j] - wi);
    }
    return Vec3{ax, ay, az};
  });
}

// The collision reaches only collision_distance (0.9 l0 against the buckets' 2.3 l0), so
// each target sums over the few bucket rows within that reach (about a quarter of the
// 27 buckets), straight from the SoA: no staging. The reach is widened by the drift
// since the sort that the grid already allows for.
void collision_rows(const ParticleView& p, const StageConstants& k, const BucketView& g,
                    const GridGeometry& geo, real drift, CandidateSoa& s) {
  fill_velocity_soa(p, s);
  fill_count_mask(s);
  const CollisionTerm term{{p, k}};
  const real cd = k.collision_distance;
  for_each_target_near(
      term, g, geo, cd + drift, s, [&](int i, const auto& self, const NearRows& rows) {
        const real *x = s.x.data(), *y = s.y.data(), *z = s.z.data();
        const real *u = s.a.data(), *v = s.b.data(), *w = s.c.data();
        const real* counts = s.count_mask.data();
        const real xi = x[i], yi = y[i], zi = z[i];
        const real ui = self.u.x, vi = self.u.y, wi = self.u.z;
        LaneSums3 acc;
        sum_rows(rows, acc, [=](LaneSums3& a, int l, int j, bool inside) {
          const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
          const real r2 = dx * dx + dy * dy + dz * dz;
          // dot(s.u - o.u, d), as CollisionTerm computes it
          const real approach = (ui - u[j]) * dx + (vi - v[j]) * dy + (wi - w[j]) * dz;
          const real cf = collision_factor(approach, r2, k);
          const bool pair = inside & pair_within(r2, cd) & (counts[j] != 0) & (approach > real(0));
          const real f = pair ? cf : real(0);
          a.x[l] += f * dx;
          a.y[l] += f * dy;
          a.z[l] += f * dz;
        });
        return acc.total();
      });
}

// One candidate's factor of the offset d in a gradient form's sum, zero where the form's
// add() skips the pair (branch-free, for the SIMD loop). p_i is the term's self pressure:
// the neighbourhood's least in the minimum form (the minimum-pressure stage before it).
template <class W>
real gradient_pair_factor(const SumGradientTerm<W>&, real p_i, real p_j, real r2, real re,
                          bool counts) {
  const real sf = sum_gradient_factor<W>(p_i, p_j, r2, re);
  return pair_within(r2, re) && counts ? sf : real(0);
}
template <class W>
real gradient_pair_factor(const MinimumGradientTerm<W>&, real p_i, real p_j, real r2, real re,
                          bool counts) {
  const real gw = gradient_weight<W>(r2, re);
  const real w = pair_within(r2, re) && counts ? gw : real(0);
  return (p_j - p_i) * w;
}

// The least staged pressure within the gradient radius of (xi, yi, zi) (MinPressureTerm's
// neighbours; the particle itself among them). A minimum does not depend on the order,
// so this is the scalar loop's result bit for bit.
real least_staged_pressure(const Staged& c, real xi, real yi, real zi, real re2) {
  const real *x = c.x.data(), *y = c.y.data(), *z = c.z.data(), *pj = c.a.data();
  const unsigned char* counts = c.counts.data();
  const real none = MinAcc{}.value;
  real least = none;
  const int m = c.size();
#pragma omp simd reduction(min : least)
  for (int j = 0; j < m; ++j) {  // branch-free (& not &&), or GCC does not vectorise it
    const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
    const real v = (dx * dx + dy * dy + dz * dz < re2) & (counts[j] != 0) ? pj[j] : none;
    least = v < least ? v : least;
  }
  return least;
}

// The pressure gradient of either form, uncorrected (Term: a term of with_gradient_form; the
// corrective matrix runs on the scalar path, cpu_backend.cpp).
template <class Term>
void gradient_rows(const Term& term, const ParticleView& p, const StageConstants& k,
                   const BucketView& g, CandidateSoa& s) {
  fill_pressure_soa(p, k, s);
  const real re = k.re_gradient;
  for_each_target(term, g, s, 1, [&](int i, const auto& self, const Staged& c) {
    const real xi = s.x[i], yi = s.y[i], zi = s.z[i];
    real pi = self.pressure;
    // The minimum form's least pressure from the same staged rows, stored as the
    // minimum-pressure stage would (which the engine then skips).
    if constexpr (Term::kReadsLeastPressure) {
      pi = std::min(least_staged_pressure(c, xi, yi, zi, k.re_gradient * k.re_gradient),
                    p.pressure[i]);
      p.min_pressure[i] = pi;
    }
    const real *x = c.x.data(), *y = c.y.data(), *z = c.z.data(), *pj = c.a.data();
    const unsigned char* counts = c.counts.data();
    real ax = 0, ay = 0, az = 0;
    const int m = c.size();
#pragma omp simd reduction(+ : ax, ay, az)
    for (int j = 0; j < m; ++j) {
      const real dx = x[j] - xi, dy = y[j] - yi, dz = z[j] - zi;
      const real r2 = dx * dx + dy * dy + dz * dz;
      const real f = gradient_pair_factor(term, pi, pj[j], r2, re, counts[j] != 0);
      ax += f * dx;
      ay += f * dy;
      az += f * dz;
    }
    return Vec3{ax, ay, az};
  });
}

}  // namespace

void min_pressure_simd(const ParticleView& p, const StageConstants& k, const BucketView& grid,
                       CandidateSoa& soa) {
  fill_pressure_soa(p, k, soa);
  const real re2 = k.re_gradient * k.re_gradient;
  for_each_target(MinPressureTerm{p, k}, grid, soa, 1, [&](int i, const auto&, const Staged& c) {
    return MinAcc{least_staged_pressure(c, soa.x[i], soa.y[i], soa.z[i], re2)};
  });
}

void viscosity_simd(Scheme scheme, const ParticleView& p, const StageConstants& k,
                    const BucketView& grid, CandidateSoa& soa) {
  if (scheme == Scheme::kPFlow)
    viscosity_rows<PFlowWeights>(p, k, grid, soa);
  else
    viscosity_rows<TextbookWeights>(p, k, grid, soa);
}

void collision_simd(const ParticleView& p, const StageConstants& k, const BucketView& grid,
                    const GridGeometry& geometry, real drift, CandidateSoa& soa) {
  collision_rows(p, k, grid, geometry, drift, soa);
}

void pressure_gradient_simd(Scheme scheme, GradientForm form, const ParticleView& p,
                            const StageConstants& k, const BucketView& grid, CandidateSoa& soa) {
  with_gradient_form(scheme, form, p, k,
                     [&](const auto& term) { gradient_rows(term, p, k, grid, soa); });
}

}  // namespace mps

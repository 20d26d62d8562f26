// Output pressure, output.pressure = "smoothed": each fluid particle's pressure replaced
// by the kernel-weighted mean of its fluid and wall neighbours',
//   Pbar_i = sum_j w(r_ij) P_j / sum_j w(r_ij)       (j != i, r_ij < re_density),
// a Shepard filter (the normalised kernel mean that SPH codes apply to their density, e.g.
// Colagrossi & Landrini 2003, J. Comput. Phys. 191, 448) on the equation of state's
// particle-scale pressure noise. The mean goes to min_pressure (scratch) and is copied
// over the fluid pressures for output only: every step recomputes the raw field first.
#pragma once

#include "physics/pair_terms.hpp"

namespace mps {

template <class W>
struct SmoothedPressureTerm : PressureTermBase {
  using Acc = WeightedMeanAcc;
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const real r2 = norm2(o.r - s.r);
    if (r2 == real(0) || r2 >= k.re_density * k.re_density || !is_pressure_neighbour(o.type, k))
      return;
    const real w = W::density(distance_of(r2), k.re_density);
    acc.weight += w;
    acc.weighted += w * o.pressure;
  }
  MPS_HD void finish(int i, const Self& s, Acc acc) const {
    p.min_pressure[i] = acc.weight > real(0) ? acc.weighted / acc.weight : s.pressure;
  }
};

}  // namespace mps

// Wall and dummy pressure extrapolated from the fluid around them (physics.wall_pressure =
// "extrapolated"): the generalised wall boundary condition of Adami, Hu & Adams (2012),
// "A generalized wall boundary condition for smoothed particle hydrodynamics", J. Comput.
// Phys. 231, 7057-7075, eq. 27:
//   P_w = sum_f w(r_wf) (P_f + rho (g - a_w) . (r_w - r_f)) / sum_f w(r_wf)
// over fluid f within the gradient radius, with the scheme's density weight; a_w is the
// wall particle's acceleration (zero unless its solid moves). The fluid near a wall then
// sees the pressure field continued into the wall, hydrostatically plus the pressure
// gradient that the wall's acceleration imposes on the fluid beside it (a piston that
// accelerates into the water pushes it by -rho a_w); the wall's own number density would
// give it the pressure of a half-empty neighbourhood.
#pragma once

#include "physics/pair_terms.hpp"
#include "physics/rigid_motion.hpp"

namespace mps {

template <class W>
struct WallPressureTerm : PressureTermBase {
  // The moving bodies' step (host or device memory, as p's arrays); null: none moves.
  const RigidSteps* moving = nullptr;
  using Acc = WeightedMeanAcc;
  struct Self {
    Vec3 r;
    Vec3 load;  // g - a_w: the body force per unit mass continued into the wall
  };
  struct Other {
    Vec3 r;
    real pressure;
    bool fluid;  // fluid, or a fluid particle's copy in this rank's halo (typed wall)
  };
  // Not a fluid particle's copy: its owner's rank extrapolates nothing for it, and the
  // halo refresh brings its pressure.
  MPS_HD bool applies(int i) const {
    return p.type[i] == kDummy || (p.type[i] == kWall && p.body[i] != kFluidCopy);
  }
  MPS_HD Self self(int i) const {
    const Vec3 r = p.pos[i];
    return {r, moving ? k.gravity - body_acceleration(*moving, p.body[i], r) : k.gravity};
  }
  MPS_HD Other other(int j) const {
    const Point q = point_of(p, j);
    return {q.r, p.pressure[j], is_fluid(q.type) || p.body[j] == kFluidCopy};
  }
  MPS_HD void add(Acc& acc, const Self& s, const Other& o) const {
    const Vec3 d = s.r - o.r;  // from the fluid particle to the wall
    const real r2 = norm2(d);
    if (r2 == real(0) || r2 >= k.re_gradient * k.re_gradient || !o.fluid) return;
    const real w = W::density(distance_of(r2), k.re_gradient);
    acc.weight += w;
    acc.weighted += w * (o.pressure + k.rho * dot(s.load, d));
  }
  MPS_HD void finish(int i, const Self&, Acc acc) const {
    const real pressure = acc.weight > real(0) ? acc.weighted / acc.weight : real(0);
    p.pressure[i] = (k.clip_negative_pressure && pressure < real(0)) ? real(0) : pressure;
  }
};

}  // namespace mps

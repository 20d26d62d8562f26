// Proc 6, the next step's dt, and the list engine's rebuild check: shared by the host's
// step loop and the GPU's (cuda/step_loop.cu), which must reach the same dt and the same
// rebuild steps to the last bit. Products are rounded before they are added, so that
// neither compiler fuses them into one FMA.
#pragma once

#include <cmath>

#include "mps/params.hpp"
#include "mps/real.hpp"

namespace mps {

MPS_HD double rounded_product(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __dmul_rn(a, b);
#else
  return a * b;
#endif
}

// The CFL and acoustic limits of the case (PhysicsParams), as products taken once.
struct TimeStepLimits {
  double fixed = 0;    // physics.dt_fixed (0: from the limits below)
  double largest = 0;  // min(dt_max, acoustic * l0 / sound speed)
  double cfl_l0 = 0;   // cfl * l0
};

inline TimeStepLimits time_step_limits(const PhysicsParams& p) {
  TimeStepLimits t;
  t.fixed = p.dt_fixed;
  t.largest =
      p.dt_max < p.acoustic * p.l0 / p.sound_speed ? p.dt_max : p.acoustic * p.l0 / p.sound_speed;
  t.cfl_l0 = p.cfl * p.l0;
  return t;
}

// The dt of the coming step from the largest speed of the last (Proc 6).
MPS_HD double next_dt(const TimeStepLimits& t, real max_speed) {
  if (t.fixed > 0) return t.fixed;
  double dt = t.largest;
  if (max_speed > 0) {
    const double cfl = t.cfl_l0 / double(max_speed);
    if (cfl < dt) dt = cfl;
  }
  return dt;
}

// Two particles approach by at most twice the largest displacement since the sort, and
// the next step moves each by about dt * speed (doubled for the step's acceleration):
// sort again before a pair within re could be missing from the lists (skin: the bucket
// side less the largest radius).
MPS_HD bool rebuild_needed(double max_displacement, double max_speed, double dt, double skin) {
  const double reach = max_displacement + rounded_product(rounded_product(2, dt), max_speed);
  return rounded_product(2, reach) >= skin;
}

}  // namespace mps

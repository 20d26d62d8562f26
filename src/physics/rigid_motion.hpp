// Moving solids on the particles: one rigid step per moving body, evaluated on the host
// (src/motion/body_pose.cpp) and applied to its wall and dummy particles by the CPU and
// GPU paths alike.
#pragma once

#include <cstdint>

#include "physics/particle_update.hpp"

namespace mps {

// A body's move over one step, from its pose at t to its pose at t + dt, and its
// velocity field at t + dt. x_new = x + shift + turn (x - pivot_old), where turn is
// R(dtheta) - I (exactly zero without rotation, so a translation adds shift alone and
// a tank's shape stays exact up to one rounding per step); u = velocity + omega x
// (x_new - pivot_new). The accelerations are the step's mean, (rate at t + dt - rate at
// t) / dt: what the extrapolated wall pressure's inertial term reads (wall_pressure.hpp).
struct RigidStep {
  int body = 0;
  Vec3 shift;
  real turn[9] = {};  // row major
  Vec3 pivot_old, pivot_new;
  Vec3 velocity, omega;
  Vec3 acceleration, angular_acceleration;
};

// The moving bodies of a step, by value (a kernel argument; a case has few of them).
struct RigidSteps {
  static constexpr int kMaxBodies = 16;
  int count = 0;
  RigidStep body[kMaxBodies];
};

MPS_HD Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

MPS_HD Vec3 times(const real m[9], Vec3 v) {
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
          m[6] * v.x + m[7] * v.y + m[8] * v.z};
}

// Velocity of the body's material point at x after the step.
MPS_HD Vec3 rigid_velocity(const RigidStep& s, Vec3 x) {
  return s.velocity + cross(s.omega, x - s.pivot_new);
}

// Acceleration of the body's material point at x (at t + dt): a + alpha x r + omega x
// (omega x r), r from the pivot.
MPS_HD Vec3 rigid_acceleration(const RigidStep& s, Vec3 x) {
  const Vec3 r = x - s.pivot_new;
  return s.acceleration + cross(s.angular_acceleration, r) + cross(s.omega, cross(s.omega, r));
}

// The acceleration of body b's point at x; zero for a body that does not move.
MPS_HD Vec3 body_acceleration(const RigidSteps& steps, int b, Vec3 x) {
  for (int k = 0; k < steps.count; ++k)
    if (steps.body[k].body == b) return rigid_acceleration(steps.body[k], x);
  return {};
}

// Moves wall and dummy particle i with its body, if that body moves this step.
MPS_HD void move_with_body(const ParticleView& p, int i, const RigidSteps& steps) {
  const std::int8_t t = p.type[i];
  if (t != kWall && t != kDummy) return;
  const int b = p.body[i];
  for (int k = 0; k < steps.count; ++k) {
    const RigidStep& s = steps.body[k];
    if (s.body != b) continue;
    const Vec3 x = p.pos[i];
    const Vec3 moved = x + s.shift + times(s.turn, x - s.pivot_old);
    p.pos[i] = moved;
    p.vel[i] = rigid_velocity(s, moved);
    sync_point(p, i);
    return;
  }
}

}  // namespace mps

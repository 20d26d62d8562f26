// Per-particle updates between the neighbour stages, shared by the CPU and GPU paths.
#pragma once

#include "neighbour/bucket_grid.hpp"
#include "physics/pair_terms.hpp"

namespace mps {

// Keeps the GPU's packed position + type record in step after an update.
MPS_HD void sync_point(const ParticleView& p, int i) {
#if defined(__CUDA_ARCH__)
  p.pos4[i] = {p.pos[i].x, p.pos[i].y, p.pos[i].z, real(p.type[i])};
#else
  (void)p;
  (void)i;
#endif
}

// A particle's position and velocity.
struct Motion {
  Vec3 pos, vel;
};

// Proc 1 + 2: u* = u + dt (viscosity + g), r* = r + dt u*  (fluid only).
MPS_HD Motion predicted(const ParticleView& p, int i, Vec3 gravity, real dt) {
  if (!is_fluid(p.type[i])) return {p.pos[i], p.vel[i]};
  const Vec3 u = p.vel[i] + dt * (p.accel[i] + gravity);
  return {p.pos[i] + dt * u, u};
}
MPS_HD void predict(const ParticleView& p, int i, Vec3 gravity, real dt) {
  if (!is_fluid(p.type[i])) return;
  const Motion m = predicted(p, i, gravity, dt);
  p.vel[i] = m.vel;
  p.pos[i] = m.pos;
  sync_point(p, i);
}

// Textbook collision: the velocity after collision (in accel) replaces u; positions stay
// (as ChkCol of the textbook's explicit program emps.cpp, which textbook_dambreak.toml
// reproduces; docs/physics.md section 6).
MPS_HD Motion collided(const ParticleView& p, int i) {
  return {p.pos[i], is_fluid(p.type[i]) ? p.accel[i] : p.vel[i]};
}
MPS_HD void apply_collision(const ParticleView& p, int i, real /*dt*/) {
  if (!is_fluid(p.type[i])) return;
  p.vel[i] = collided(p, i).vel;
}

// After a fluid particle's move: one that left the domain becomes inactive; one whose
// state is no longer finite stays fluid, so that the step's speed check reports the fault
// and stops the run.
MPS_HD void moved(const ParticleView& p, int i, const GridGeometry& g) {
  const real s = norm2(p.pos[i]) + norm2(p.vel[i]);
  const bool finite = s == s && s <= real(3.0e38);
  if (finite && bucket_of(p.pos[i], g) < 0) p.type[i] = kInactive;
  sync_point(p, i);
}

// Proc 5: u = u* - dt grad P / rho, r = r* + dt (u - u*) (accel = -grad P / rho).
MPS_HD Motion corrected(const ParticleView& p, int i, real dt) {
  if (!is_fluid(p.type[i])) return {p.pos[i], p.vel[i]};
  return {p.pos[i] + (dt * dt) * p.accel[i], p.vel[i] + dt * p.accel[i]};
}
MPS_HD void correct(const ParticleView& p, int i, real dt, const GridGeometry& g) {
  if (!is_fluid(p.type[i])) return;
  const Motion m = corrected(p, i, dt);
  p.vel[i] = m.vel;
  p.pos[i] = m.pos;
  moved(p, i, g);
}

// Particle shifting: r = r + dr (dr in accel, from ParticleShiftTerm); the velocity is
// not corrected for the shift (docs/physics.md section 10).
MPS_HD void apply_shift(const ParticleView& p, int i, const GridGeometry& g) {
  if (!is_fluid(p.type[i])) return;
  p.pos[i] += p.accel[i];
  moved(p, i, g);
}

// The update a split stage's first part leaves to its second (StagePart, in
// solver/step_backend.hpp): the halo's pack applies it to its copy of the sent slots'
// values, as the stage's update will apply it to the particles.
enum class DeferredUpdate { kNone, kPredict, kCollision, kCorrect };

MPS_HD Motion motion_after(DeferredUpdate u, const ParticleView& p, int i, Vec3 gravity, real dt) {
  if (u == DeferredUpdate::kPredict) return predicted(p, i, gravity, dt);
  if (u == DeferredUpdate::kCollision) return collided(p, i);
  if (u == DeferredUpdate::kCorrect) return corrected(p, i, dt);
  return {p.pos[i], p.vel[i]};
}

// Squared speed of a fluid particle (0 for others); +inf when its state is not finite,
// so that a max-reduction reports the fault instead of dropping NaN.
MPS_HD real fluid_speed2(const ParticleView& p, int i) {
  if (!is_fluid(p.type[i])) return real(0);
  const real s = norm2(p.vel[i]) + real(0) * norm2(p.pos[i]);
  return s == s && s <= real(3.0e38) ? s : real(INFINITY);
}

}  // namespace mps

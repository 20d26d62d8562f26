// Launchers of the GPU stages, one file per stage. All take plain device pointers.
#pragma once

#include <cuda_runtime.h>

#include "mps/params.hpp"
#include "neighbour/bucket_grid.hpp"
#include "neighbour_engines.cuh"
#include "physics/halo_values.hpp"
#include "physics/pair_terms.hpp"
#include "physics/particle_update.hpp"
#include "physics/rigid_motion.hpp"
#include "step_reductions.cuh"

namespace mps::cuda {

struct StageArgs {
  ParticleView p;  // device pointers
  StageConstants k;
  DeviceBuckets g;
  EngineConfig cfg;
  Scheme scheme = Scheme::kPFlow;
  GradientForm gradient_form = GradientForm::kSum;
  GradientCorrection gradient_correction = GradientCorrection::kNone;
  cudaStream_t stream = nullptr;
};

// Neighbour passes: raw results in accel / number_density + pressure / min_pressure.
void launch_viscosity(const StageArgs& a);
void launch_collision(const StageArgs& a);
// What a step's density pass also does for the collision on the list engine, a launch
// fewer each (not with the continuity model, which reads the velocities): take each fluid
// particle's velocity
// after collision (launch_apply_collision's copy), or compute the collision in the same
// walk (DensityAndCollisionTerm), its velocities left in accel for the gradient pass.
enum class CollisionInDensity { kNone, kTakeVelocities, kCompute };
// d_dt: the step's dt on the device (the continuity model's mid-step; 0 for output).
void launch_number_density(const StageArgs& a, const double* d_dt,
                           CollisionInDensity collision = CollisionInDensity::kNone);
void launch_min_pressure(const StageArgs& a);
// then_collided (list engine): each fluid particle first takes its velocity after
// collision from accel.
void launch_pressure_gradient(const StageArgs& a, bool then_collided = false);
void launch_particle_shift(const StageArgs& a);
// Options: extrapolated wall pressures after the density; smoothed output pressure.
// d_moving: the moving solids' step on the device (the walls' acceleration).
void launch_wall_pressure(const StageArgs& a, const RigidSteps* d_moving);
void launch_smoothed_pressure(const StageArgs& a);

// A decomposed run's halo: the values at `slots` packed into `out` (count x width) or
// unpacked from `in` (physics/halo_values.hpp). The motion is packed as `update` leaves
// it (a split stage's update still to run; dt: the step's, on the device).
struct PackUpdate {
  DeferredUpdate kind = DeferredUpdate::kNone;
  Vec3 gravity{};
  const double* dt = nullptr;
};
void launch_pack_halo(const ParticleView& p, HaloFields f, const PackUpdate& update,
                      const int* slots, int count, real* out, cudaStream_t stream);
void launch_unpack_halo(const ParticleView& p, HaloFields f, const int* slots, int count,
                        const real* in, cudaStream_t stream);

// Moving solids' wall and dummy particles to their pose after the step (before the sort).
void launch_move_solids(const ParticleView& p, const RigidSteps& steps, cudaStream_t stream);
// Per-particle updates; d_dt is the step's dt in device memory.
void launch_predict(const StageArgs& a, const double* d_dt);
void launch_apply_collision(const StageArgs& a, const double* d_dt);
// The continuity density model's compression, after launch_number_density's pass.
void launch_advance_compression(const StageArgs& a, const double* d_dt);
// Proc 5, and the step's reductions where on (displacements from d_ref; none without it).
void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid,
                    const Vec4* d_ref, const StepReductions& reductions);
// Particle shifting's move (after launch_particle_shift), and the reductions where on.
void launch_apply_shift(const StageArgs& a, const GridGeometry& grid, const Vec4* d_ref,
                        const StepReductions& reductions);

}  // namespace mps::cuda

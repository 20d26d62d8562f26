// Textbook collision step: velocity after collision, then the position correction.
#include "per_particle.cuh"
#include "physics/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {

void launch_collision(const StageArgs& a) {
  DeviceBuckets g = a.g;
  if (g.collision_list.count != nullptr) g.list = g.collision_list;
  launch_engine(CollisionTerm{a.p, a.k}, g, a.cfg, a.stream, "collision");
}

void launch_apply_collision(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  launch_per_particle(p.n, a.stream, "apply collision",
                      [=] __device__(int i) { apply_collision(p, i, real(*d_dt)); });
}

}  // namespace mps::cuda

// Proc 3: number density and, fused, the pressure from the equation of state; or, with
// the continuity density model, the compression's rate and its advance
// (physics/continuity_density.hpp).
#include "number_density.cuh"
#include "per_particle.cuh"

namespace mps::cuda {

void launch_number_density(const StageArgs& a, const double* d_dt, CollisionInDensity collision) {
  with_engine_set(
      a.cfg, [&](auto set) { launch_number_density_in<decltype(set)::value>(a, d_dt, collision); });
}

void launch_advance_compression(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  const StageConstants k = a.k;
  launch_per_particle(p.n, a.stream, "advance compression",
                      [=] __device__(int i) { advance_compression(p, i, real(*d_dt), k); });
}

}  // namespace mps::cuda

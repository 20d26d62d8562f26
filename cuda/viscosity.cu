// Proc 1 + 2: viscosity Laplacian, then predicted velocity and position.
#include "per_particle.cuh"
#include "physics/particle_update.hpp"
#include "viscosity.cuh"

namespace mps::cuda {

void launch_viscosity(const StageArgs& a) {
  with_engine_set(a.cfg, [&](auto set) { launch_viscosity_in<decltype(set)::value>(a); });
}

void launch_predict(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  const Vec3 g = a.k.gravity;
  launch_per_particle(p.n, a.stream, "predict",
                      [=] __device__(int i) { predict(p, i, g, real(*d_dt)); });
}

}  // namespace mps::cuda

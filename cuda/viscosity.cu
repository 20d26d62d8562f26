// Proc 1 + 2: viscosity Laplacian, then predicted velocity and position.
#include "per_particle.cuh"
#include "physics/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {

void launch_viscosity(const StageArgs& a) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine(ViscosityTerm<PFlowWeights>{a.p, a.k}, a.g, a.cfg, a.stream, "viscosity");
  else
    launch_engine(ViscosityTerm<TextbookWeights>{a.p, a.k}, a.g, a.cfg, a.stream, "viscosity");
}

void launch_predict(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  const Vec3 g = a.k.gravity;
  launch_per_particle(p.n, a.stream, "predict",
                      [=] __device__(int i) { predict(p, i, g, real(*d_dt)); });
}

}  // namespace mps::cuda

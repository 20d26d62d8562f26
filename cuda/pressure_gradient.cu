// Proc 4 + 5: pressure gradient, then the corrected velocity and position.
#include "mps/particle_update.hpp"
#include "per_particle.cuh"
#include "stages.hpp"

namespace mps::cuda {

void launch_pressure_gradient(const StageArgs& a) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine(PFlowGradientTerm{a.p, a.k}, a.g, a.cfg, a.stream, "pressure gradient");
  else
    launch_engine(TextbookGradientTerm{a.p, a.k}, a.g, a.cfg, a.stream, "pressure gradient");
}

void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid) {
  const ParticleView p = a.p;
  launch_per_particle(p.n, a.stream, "correct",
                      [=] __device__(int i) { correct(p, i, real(*d_dt), grid); });
}

}  // namespace mps::cuda

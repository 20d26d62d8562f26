// Proc 3: number density and, fused, the pressure from the equation of state; or, with
// the continuity density model, the compression's rate and its advance
// (physics/continuity_density.hpp).
#include "per_particle.cuh"
#include "physics/continuity_density.hpp"
#include "stages.hpp"

namespace mps::cuda {

template <class W>
void launch_density_pass(const StageArgs& a, const double* d_dt) {
  if (a.k.continuity)
    launch_engine(ContinuityDensityTerm<W>{a.p, a.k, d_dt}, a.g, a.cfg, a.stream,
                  "continuity density");
  else
    launch_engine(NumberDensityTerm<W>{a.p, a.k}, a.g, a.cfg, a.stream, "number density");
}

void launch_number_density(const StageArgs& a, const double* d_dt) {
  if (a.scheme == Scheme::kPFlow)
    launch_density_pass<PFlowWeights>(a, d_dt);
  else
    launch_density_pass<TextbookWeights>(a, d_dt);
}

void launch_advance_compression(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  const StageConstants k = a.k;
  launch_per_particle(p.n, a.stream, "advance compression",
                      [=] __device__(int i) { advance_compression(p, i, real(*d_dt), k); });
}

}  // namespace mps::cuda

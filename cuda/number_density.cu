// Proc 3: number density and, fused, the pressure from the equation of state; or, with
// the continuity density model, the compression's rate and its advance
// (physics/continuity_density.hpp).
#include <stdexcept>

#include "per_particle.cuh"
#include "physics/continuity_density.hpp"
#include "stages.hpp"

namespace mps::cuda {

namespace {

template <class W>
void launch_density_pass(const StageArgs& a, const double* d_dt, CollisionInDensity collision) {
  if (a.k.continuity) {
    if (collision != CollisionInDensity::kNone)
      throw std::logic_error("the continuity density reads the velocities");
    return launch_engine(ContinuityDensityTerm<W>{a.p, a.k, d_dt}, a.g, a.cfg, a.stream,
                         "continuity density");
  }
  const NumberDensityTerm<W> term{a.p, a.k};
  switch (collision) {
    case CollisionInDensity::kNone:
      return launch_engine(term, a.g, a.cfg, a.stream, "number density");
    case CollisionInDensity::kTakeVelocities:
      return launch_list_engine(ThenCollided<NumberDensityTerm<W>>{term}, a.g, a.cfg, a.stream,
                                "number density, the collided velocities taken");
    case CollisionInDensity::kCompute:
      return launch_list_engine(DensityAndCollisionTerm<W>{a.p, a.k}, a.g, a.cfg, a.stream,
                                "number density and collision");
  }
}

}  // namespace

void launch_number_density(const StageArgs& a, const double* d_dt, CollisionInDensity collision) {
  if (a.scheme == Scheme::kPFlow)
    launch_density_pass<PFlowWeights>(a, d_dt, collision);
  else
    launch_density_pass<TextbookWeights>(a, d_dt, collision);
}

void launch_advance_compression(const StageArgs& a, const double* d_dt) {
  const ParticleView p = a.p;
  const StageConstants k = a.k;
  launch_per_particle(p.n, a.stream, "advance compression",
                      [=] __device__(int i) { advance_compression(p, i, real(*d_dt), k); });
}

}  // namespace mps::cuda

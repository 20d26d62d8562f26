// Proc 3's passes for one set of engines (EngineSet): number_density.cu instantiates the
// four-lane list engine's, other_engines.cu the rest.
#pragma once

#include <stdexcept>

#include "physics/continuity_density.hpp"
#include "stages.hpp"

namespace mps::cuda {

template <EngineSet kSet, class W>
void launch_density_pass(const StageArgs& a, const double* d_dt, CollisionInDensity collision) {
  if (a.k.continuity) {
    if (collision != CollisionInDensity::kNone)
      throw std::logic_error("the continuity density reads the velocities");
    return launch_engine<kSet>(ContinuityDensityTerm<W>{a.p, a.k, d_dt}, a.g, a.cfg, a.stream,
                               "continuity density");
  }
  const NumberDensityTerm<W> term{a.p, a.k};
  switch (collision) {
    case CollisionInDensity::kNone:
      return launch_engine<kSet>(term, a.g, a.cfg, a.stream, "number density");
    case CollisionInDensity::kTakeVelocities:
      return launch_list_engine<kSet>(ThenCollided<NumberDensityTerm<W>>{term}, a.g, a.cfg,
                                      a.stream, "number density, the collided velocities taken");
    case CollisionInDensity::kCompute:
      return launch_list_engine<kSet>(DensityAndCollisionTerm<W>{a.p, a.k}, a.g, a.cfg, a.stream,
                                      "number density and collision");
  }
}

template <EngineSet kSet>
void launch_number_density_in(const StageArgs& a, const double* d_dt,
                              CollisionInDensity collision) {
  if (a.scheme == Scheme::kPFlow)
    launch_density_pass<kSet, PFlowWeights>(a, d_dt, collision);
  else
    launch_density_pass<kSet, TextbookWeights>(a, d_dt, collision);
}

extern template void launch_number_density_in<EngineSet::kOthers>(const StageArgs&, const double*,
                                                                  CollisionInDensity);

}  // namespace mps::cuda

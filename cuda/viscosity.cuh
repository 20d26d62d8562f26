// Proc 1's pass for one set of engines (EngineSet): viscosity.cu instantiates the four-lane
// list engine's, other_engines.cu the rest.
#pragma once

#include "stages.hpp"

namespace mps::cuda {

template <EngineSet kSet>
void launch_viscosity_in(const StageArgs& a) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine<kSet>(ViscosityTerm<PFlowWeights>{a.p, a.k}, a.g, a.cfg, a.stream, "viscosity");
  else
    launch_engine<kSet>(ViscosityTerm<TextbookWeights>{a.p, a.k}, a.g, a.cfg, a.stream,
                        "viscosity");
}

extern template void launch_viscosity_in<EngineSet::kOthers>(const StageArgs&);

}  // namespace mps::cuda

// Proc 3: number density and, fused, the pressure from the equation of state.
#include "stages.hpp"

namespace mps::cuda {

void launch_number_density(const StageArgs& a) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine(NumberDensityTerm<PFlowWeights>{a.p, a.k}, a.g, a.cfg, a.stream,
                  "number density");
  else
    launch_engine(NumberDensityTerm<TextbookWeights>{a.p, a.k}, a.g, a.cfg, a.stream,
                  "number density");
}

}  // namespace mps::cuda

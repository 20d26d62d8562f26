// The split stages' kernels of every engine but the four-lane list engine: a module of
// their own, which CUDA loads only where such an engine runs (EngineSet).
#include "number_density.cuh"
#include "pressure_gradient.cuh"
#include "viscosity.cuh"

namespace mps::cuda {

template void launch_viscosity_in<EngineSet::kOthers>(const StageArgs&);
template void launch_number_density_in<EngineSet::kOthers>(const StageArgs&, const double*,
                                                           CollisionInDensity);
template void launch_pressure_gradient_in<EngineSet::kOthers>(const StageArgs&, bool);

}  // namespace mps::cuda

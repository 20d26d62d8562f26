// Proc 4 + 5: pressure gradient, then the corrected velocity and position.
#include "physics/particle_update.hpp"
#include "pressure_gradient.cuh"

namespace mps::cuda {

void launch_pressure_gradient(const StageArgs& a, bool then_collided) {
  with_engine_set(a.cfg, [&](auto set) {
    launch_pressure_gradient_in<decltype(set)::value>(a, then_collided);
  });
}

void launch_correct(const StageArgs& a, const double* d_dt, const GridGeometry& grid,
                    const Vec4* d_ref, const StepReductions& reductions) {
  const ParticleView p = a.p;
  launch_update_and_reduce(
      p, [=] __device__(int i) { correct(p, i, real(*d_dt), grid); }, d_ref, reductions, a.stream,
      "correct");
}

}  // namespace mps::cuda

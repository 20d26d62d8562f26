// Options of issue 14 on the GPU, through the same terms as the CPU: wall and dummy
// pressures extrapolated from the fluid after the density pass (wall_pressure.hpp), and
// the kernel-weighted pressure for output (smoothed_pressure.hpp).
#include "per_particle.cuh"
#include "physics/smoothed_pressure.hpp"
#include "physics/wall_pressure.hpp"
#include "stages.hpp"

namespace mps::cuda {

void launch_wall_pressure(const StageArgs& a, const RigidSteps* d_moving) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine(WallPressureTerm<PFlowWeights>{{a.p, a.k}, d_moving}, a.g, a.cfg, a.stream,
                  "wall pressure");
  else
    launch_engine(WallPressureTerm<TextbookWeights>{{a.p, a.k}, d_moving}, a.g, a.cfg, a.stream,
                  "wall pressure");
}

// The smoothed field goes through min_pressure (scratch), then replaces the fluid's.
void launch_smoothed_pressure(const StageArgs& a) {
  if (a.scheme == Scheme::kPFlow)
    launch_engine(SmoothedPressureTerm<PFlowWeights>{a.p, a.k}, a.g, a.cfg, a.stream,
                  "smoothed pressure");
  else
    launch_engine(SmoothedPressureTerm<TextbookWeights>{a.p, a.k}, a.g, a.cfg, a.stream,
                  "smoothed pressure");
  const ParticleView p = a.p;
  launch_per_particle(p.n, a.stream, "smoothed pressure: store", [=] __device__(int i) {
    if (is_fluid(p.type[i])) p.pressure[i] = p.min_pressure[i];
  });
}

}  // namespace mps::cuda

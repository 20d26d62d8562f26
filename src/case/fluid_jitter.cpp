#include "case/fluid_jitter.hpp"

#include <random>

namespace mps {

void jitter_fluid(ParticleSet& p, double l0, int dim, double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude * l0, amplitude * l0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    Vec3& r = p.position[i];
    r.x += real(u(rng));
    r.y += real(u(rng));
    if (dim == 3) r.z += real(u(rng));
  }
}

}  // namespace mps

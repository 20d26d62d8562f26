// A decomposed run's halo on the device: the values of the listed slots packed into one
// buffer (to the peers) or unpacked from it (into the halo copies), with the same
// evaluator as the CPU's (physics/halo_values.hpp), so that only the halo crosses to
// the host. After a split stage's first part the pack applies the update the second
// part will (physics/particle_update.hpp), so the values leave before the rest computes.
#include "per_particle.cuh"
#include "physics/halo_values.hpp"
#include "physics/particle_update.hpp"
#include "stages.hpp"

namespace mps::cuda {

void launch_pack_halo(const ParticleView& p, HaloFields f, const PackUpdate& update,
                      const int* slots, int count, real* out, cudaStream_t stream) {
  const int w = halo_width(f);
  if (f == HaloFields::kPressure || update.kind == DeferredUpdate::kNone) {
    launch_per_particle(count, stream, "pack halo",
                        [=] __device__(int k) { pack_halo(f, p, slots[k], out + k * w); });
    return;
  }
  launch_per_particle(count, stream, "pack halo, updated", [=] __device__(int k) {
    const Motion m = motion_after(update.kind, p, slots[k], update.gravity, real(*update.dt));
    pack_motion(m.pos, m.vel, out + k * w);
  });
}

void launch_unpack_halo(const ParticleView& p, HaloFields f, const int* slots, int count,
                        const real* in, cudaStream_t stream) {
  const int w = halo_width(f);
  launch_per_particle(count, stream, "unpack halo",
                      [=] __device__(int k) { unpack_halo(f, p, slots[k], in + k * w); });
}

}  // namespace mps::cuda

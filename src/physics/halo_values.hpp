// The values a halo refresh carries (src/mpi/halo_exchange.cpp), packed per particle
// as reals so that one buffer layout serves every backend: the CPU packs its host
// arrays, the GPU packs on the device (cuda/halo_values.cu) and only the packed slots
// cross to the host.
#pragma once

#include <vector>

#include "mps/real.hpp"
#include "physics/particle_view.hpp"

namespace mps {

enum class HaloFields {
  kMotion,       // position and velocity of every copy: at the step's begin (after the
                 // corrector, and after the moving solids' walls moved)
  kFluidMotion,  // position and velocity of the fluid copies alone: after the
                 // prediction, the collision and the corrector (walls move only between
                 // steps, before the step's begin)
  kPressure,     // pressure, number density and compression: after the density stage
};

MPS_HD constexpr int halo_width(HaloFields f) {
  return f == HaloFields::kPressure ? 3 : 6;
}

// One list each for a decomposed run's halo, in its messages' order: of the local
// particles that went out as copies to the peers (sent) and of the copies here
// (received), every one and the fluid ones among them (HaloFields::kFluidMotion).
template <class List>
struct HaloLists {
  List sent, received, sent_fluid, received_fluid;
  const List& sent_for(HaloFields f) const {
    return f == HaloFields::kFluidMotion ? sent_fluid : sent;
  }
  const List& received_for(HaloFields f) const {
    return f == HaloFields::kFluidMotion ? received_fluid : received;
  }
};
// The halo's slots: local indices after the latest sort.
using HaloSlots = HaloLists<std::vector<int>>;

// Where a refresh's packed values are when MPI sends and receives them: host memory
// (pinned where the state is on a GPU), or the GPU's own for a CUDA-aware MPI library.
enum class HaloMemory { kHost, kDevice };

// One refresh's packed values: the sent slots' (`sent`) and room for the received
// slots' (`received`), halo_width reals a slot, in the order of the slot lists.
struct HaloBuffers {
  const real* sent;
  real* received;
};

MPS_HD void pack_motion(Vec3 r, Vec3 u, real* out) {
  out[0] = r.x, out[1] = r.y, out[2] = r.z, out[3] = u.x, out[4] = u.y, out[5] = u.z;
}

MPS_HD void pack_halo(HaloFields f, const ParticleView& p, int i, real* out) {
  if (f != HaloFields::kPressure) {
    pack_motion(p.pos[i], p.vel[i], out);
  } else {
    out[0] = p.pressure[i], out[1] = p.number_density[i], out[2] = p.compression[i];
  }
}

// The copy keeps its own type (a fluid copy is a wall here); the GPU's packed points
// follow the position.
MPS_HD void unpack_halo(HaloFields f, const ParticleView& p, int i, const real* in) {
  if (f != HaloFields::kPressure) {
    p.pos[i] = {in[0], in[1], in[2]};
    p.vel[i] = {in[3], in[4], in[5]};
    if (p.pos4) p.pos4[i] = {in[0], in[1], in[2], real(p.type[i])};
  } else {
    p.pressure[i] = in[0], p.number_density[i] = in[1], p.compression[i] = in[2];
  }
}

// Host loops over a list of slots (the CPU backend and the whole-state path).
inline void pack_halo_slots(HaloFields f, const ParticleView& p, const std::vector<int>& slots,
                            std::vector<real>& out) {
  const int w = halo_width(f);
  out.resize(slots.size() * w);
  for (std::size_t k = 0; k < slots.size(); ++k) pack_halo(f, p, slots[k], out.data() + k * w);
}

inline void unpack_halo_slots(HaloFields f, const ParticleView& p, const std::vector<int>& slots,
                              const std::vector<real>& in) {
  const int w = halo_width(f);
  for (std::size_t k = 0; k < slots.size(); ++k) unpack_halo(f, p, slots[k], in.data() + k * w);
}

}  // namespace mps

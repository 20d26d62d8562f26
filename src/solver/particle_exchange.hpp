// A decomposed run's exchange of whole particles at a rebuild (src/mpi/halo_exchange.cpp)
// on host arrays: what the CPU backend does in place and the halo's host path does with
// the whole state on the host. The CUDA backend does the same on the device
// (cuda/particle_exchange.cu), deciding by the same ExchangeBoxes.
#pragma once

#include <cstdint>
#include <vector>

#include "mps/particles.hpp"
#include "neighbour/exchange_boxes.hpp"

namespace mps {

enum class ExchangeKind {
  kMigrate,  // the particles leave this rank for their owner (or the peer nearest it)
  kHalo,     // copies of the particles a peer's stencils reach; the particles stay
};

// [k]: the packed records (ParticleSet::pack) bound for peer k, in the particles' order.
using PeerRecords = std::vector<std::vector<unsigned char>>;

// The records of the active particles bound for each peer (ExchangeBoxes::destination
// or halo_copy_to); kMigrate also removes those particles, keeping the others' order.
PeerRecords take_for_peers(ParticleSet& p, ExchangeKind kind, const ExchangeBoxes& boxes);
// Appends the records; kHalo: as halo copies, a fluid copy typed kWall with body
// kFluidCopy (the pair terms read it, the per-particle stages never move it, and it never
// counts in dt).
void add_records(ParticleSet& p, ExchangeKind kind, const std::vector<unsigned char>& records);
// Removes the particles whose ids are listed (ascending), keeping the others' order.
void remove_ids(ParticleSet& p, const std::vector<std::int64_t>& sorted_ids);
// The id and the type in a packed record.
std::int64_t record_id(const unsigned char* record);
std::int8_t record_type(const unsigned char* record);

}  // namespace mps

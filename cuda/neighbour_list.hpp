// The paper's future work: a particle-registration (Verlet) list. Every active particle
// lists the particles within the bucket side, re * (1 + skin), found through its 27
// buckets once per sort; the neighbour passes then read ~40 list entries instead of
// ~250 bucket candidates. Between sorts the list and the bucket ranges stay valid while
// no particle has moved more than skin * re / 2 since the sort (NeighbourSearch checks).
#pragma once

#include <cuda_runtime.h>

#include "device_buffer.hpp"
#include "neighbour_engines.cuh"
#include "physics/particle_view.hpp"

namespace mps::cuda {

class NeighbourList {
 public:
  NeighbourList();
  ~NeighbourList();
  NeighbourList(const NeighbourList&) = delete;
  NeighbourList& operator=(const NeighbourList&) = delete;

  // Lists the particles within `radius` of each active particle of p (sorted by bucket,
  // ranges in g), in the order the thread engine visits them, with either builder
  // (the tile builder needs g's tiles cut); compact: as 16-bit offsets where every
  // offset fits. When a particle has more neighbours than the capacity, grows it and
  // builds again (one host sync per build).
  void build(const ParticleView& p, const DeviceBuckets& g, real radius, bool compact,
             ListBuilder builder, cudaStream_t stream);
  // The build in three parts, so that a CUDA graph can hold the launches: prepare
  // allocates for n particles in the form asked for; launch only enqueues (capturable);
  // complete waits for it and says whether the list is whole (false: the capacity or the
  // form changed, prepare and launch again).
  void prepare(int n, bool compact);
  void launch(const ParticleView& p, const DeviceBuckets& g, real radius, ListBuilder builder,
              cudaStream_t stream);
  bool complete(int n, cudaStream_t stream);
  static constexpr int kInitialCapacity = 64;
  static constexpr int kInitialNearCapacity = 32;
  // A second, short list from the same walk (the threads builder's): each particle's
  // entries within near_radius, in the list's order and form (0: none). The collision
  // reads it (EngineEntry::collision_list). Takes effect at the next prepare.
  void set_near_radius(real near_radius) { near_radius_ = near_radius; }
  real near_radius() const { return near_radius_; }
  // Whether dummy particles get lists (needs_neighbours: only where a stage sums for
  // them); fluid and wall particles always do.
  void set_lists_dummies(bool on) { dummies_ = on; }
  bool lists_dummies() const { return dummies_; }

  DeviceList view() const;
  // The short list (count nullptr where there is none).
  DeviceList near_view() const;
  // The entries' storage, in whichever form is in use (identifies the list's memory).
  const void* entries() const {
    return compact_ ? static_cast<const void*>(offset_.get()) : index_.get();
  }
  const void* near_entries() const {
    return compact_ ? static_cast<const void*>(near_offset_.get()) : near_index_.get();
  }
  int capacity() const { return capacity_; }
  int near_capacity() const { return near_radius_ > 0 ? near_capacity_ : 0; }
  bool compact() const { return compact_; }
  // The form asked for at the last build (compact() may have fallen back from it).
  bool asked_compact() const { return asked_compact_; }
  std::size_t bytes() const {
    return (index_.size() + near_index_.size() + count_.size() + near_count_.size()) * sizeof(int) +
           (offset_.size() + near_offset_.size()) * sizeof(short);
  }

 private:
  int capacity_ = kInitialCapacity, near_capacity_ = kInitialNearCapacity, pitch_ = 0;
  real near_radius_ = 0;
  bool compact_ = false, asked_compact_ = false, dummies_ = true;
  DeviceBuffer<int> count_, index_, near_count_, near_index_, stats_;
  DeviceBuffer<short> offset_, near_offset_;
  int* h_stats_ = nullptr;  // pinned
};

}  // namespace mps::cuda

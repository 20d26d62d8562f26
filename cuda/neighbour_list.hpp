// The paper's future work: a particle-registration (Verlet) list. Every active particle
// lists the particles within the bucket side, re * (1 + skin), found through its 27
// buckets once per sort; the neighbour passes then read ~40 list entries instead of
// ~250 bucket candidates. Between sorts the list and the bucket ranges stay valid while
// no particle has moved more than skin * re / 2 since the sort (NeighbourSearch checks).
#pragma once

#include <cuda_runtime.h>

#include <type_traits>

#include "device_buffer.hpp"
#include "neighbour_engines.cuh"
#include "physics/particle_view.hpp"

namespace mps::cuda {

// Whether a build's lists are whole, from its statistics (the largest counts and the
// compact form's overflow flag): read by the host after a build and by the GPU's step
// loop after a rebuild inside it.
struct ListFit {
  static constexpr int kStats = 3;      // largest count, compact overflow, short list's largest
  const int* stats = nullptr;           // device
  int capacity = 0, near_capacity = 0;  // near_capacity 0: no short list
  bool compact = false;
  MPS_HD static bool fits(const int* s, int capacity, int near_capacity, bool compact) {
    return s[0] <= capacity && !(compact && s[1] != 0) &&
           !(near_capacity > 0 && s[2] > near_capacity);
  }
};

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
  // The last launch's statistics on the device, with what they are checked against.
  ListFit fit() const;
  static constexpr int kInitialCapacity = 64;
  static constexpr int kInitialNearCapacity = 32;
  // A second, short list from the same walk (the threads or rows builders'): each particle's
  // entries within near_radius, in the list's order and form (0: none). The collision
  // reads it (EngineEntry::collision_list). Takes effect at the next prepare.
  void set_near_radius(real near_radius) { near_radius_ = near_radius; }
  real near_radius() const { return near_radius_; }
  // Whether dummy particles get lists (needs_neighbours: only where a stage sums for
  // them); fluid and wall particles always do.
  void set_lists_dummies(bool on) { dummies_ = on; }
  bool lists_dummies() const { return dummies_; }

  // The entries' interleave (DeviceList::lanes) from the next build.
  void set_lanes(int lanes) { asked_lanes_ = lanes; }
  int lanes() const { return asked_lanes_; }
  // Whether each build also lists the fluid particles' numbers (DeviceList::fluid), from
  // the next prepare, where the particles fill the GPU (as kRowsWhenFew's threshold).
  void set_fluid_index(bool on) { asked_fluid_index_ = on; }
  bool fluid_index() const { return asked_fluid_index_; }

  DeviceList view() const;
  // The short list (count nullptr where there is none).
  DeviceList near_view() const;
  // The entries' storage, in whichever form is in use (identifies the list's memory).
  const void* entries() const { return list_.data(compact_); }
  const void* near_entries() const { return near_.data(compact_); }
  int capacity() const { return list_.capacity; }
  // For tests: the next prepare allocates this many entries a particle.
  void set_capacity(int capacity) { list_.capacity = capacity; }
  int near_capacity() const { return near_radius_ > 0 ? near_.capacity : 0; }
  bool compact() const { return compact_; }
  // The form asked for at the last build (compact() may have fallen back from it).
  bool asked_compact() const { return asked_compact_; }
  std::size_t bytes() const { return list_.bytes() + near_.bytes(); }
  // The builder that builds for n particles (ListBuilder::kRowsWhenFew chooses by n).
  ListBuilder builder_for(ListBuilder builder, int n) const;

 private:
  // One list's storage: a count per particle and up to `capacity` entries each, entry k of
  // particle i at list_slot(pitch, lanes, i, k), as 16-bit offsets (compact) or 32-bit
  // indices; only the form in use holds memory.
  struct Entries {
    int capacity;
    DeviceBuffer<int> count, index;
    DeviceBuffer<short> offset;
    void resize(int n, bool compact);  // for n particles (0: none)
    DeviceList view(bool compact, int pitch, int lanes) const;
    const void* data(bool compact) const {
      return compact ? static_cast<const void*>(offset.get()) : index.get();
    }
    template <class Entry>
    Entry* at() {
      if constexpr (std::is_same_v<Entry, short>)
        return offset.get();
      else
        return index.get();
    }
    std::size_t bytes() const {
      return (count.size() + index.size()) * sizeof(int) + offset.size() * sizeof(short);
    }
  };
  // launch() in the form in use (Entry: short for compact, int otherwise).
  template <class Entry>
  void launch_as(const ParticleView& p, const DeviceBuckets& g, real radius, ListBuilder builder,
                 cudaStream_t stream);

  // The fluid's numbers in order and their count (DeviceList::fluid), by a selection over
  // the particles' types after each build; empty where not asked for.
  struct FluidIndex {
    DeviceBuffer<int> number, count;
    DeviceBuffer<unsigned char> scratch;  // the selection's temporary storage
    void resize(int n);
    void launch(const ParticleView& p, cudaStream_t stream);
  };

  static constexpr int kStats = ListFit::kStats;
  Entries list_{kInitialCapacity, {}, {}, {}}, near_{kInitialNearCapacity, {}, {}, {}};
  int asked_lanes_ = 1, lanes_ = 1;  // the interleave asked for, and prepared
  int pitch_ = 0;
  real near_radius_ = 0;
  bool compact_ = false, asked_compact_ = false, dummies_ = true;
  bool asked_fluid_index_ = false;
  FluidIndex fluid_;
  int few_particles_ = 0;  // fewer than this: kRowsWhenFew builds by rows
  DeviceBuffer<int> stats_;
  int* h_stats_ = nullptr;  // pinned
};

}  // namespace mps::cuda

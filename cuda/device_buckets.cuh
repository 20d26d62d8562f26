// The bucket ranges and the neighbour list as the GPU engines read them: plain device
// pointers and sizes.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>

#include "neighbour/bucket_grid.hpp"
#include "solver/engine_table.hpp"

namespace mps::cuda {

// Where entry k of particle i lies in a list of `lanes` interleaved lanes (pitch: the
// particles): row k / lanes, at i lanes + k % lanes. With one lane, entry k is at
// k pitch + i (coalesced over consecutive particles, the walk of a thread a particle);
// with the lanes of the engine's walk, the 4 lanes of 8 consecutive particles read one
// contiguous 64-byte run of a row at each step instead of 16 bytes of 4 rows.
MPS_HD std::size_t list_slot(int pitch, int lanes, int i, int k) {
  return (std::size_t(k / lanes) * std::size_t(pitch) + std::size_t(i)) * std::size_t(lanes) +
         std::size_t(k % lanes);
}

// A neighbour list on the device: particle i's k-th neighbour (k < count[i]) is entry
// list_slot(pitch, lanes, i, k): the particle number itself in index, or, in the compact
// form, its offset j - i in offset (half the bytes; used when every offset fits 16 bits).
struct DeviceList {
  const int* count = nullptr;
  const int* index = nullptr;
  const short* offset = nullptr;
  int pitch = 0;
  int lanes = 1;  // the interleave (EngineEntry::list_interleaved: the engine's lanes)
  // The fluid particles' numbers in order, *fluid_count of them, found with the list: a
  // pass over the fluid alone walks these, so that no lane idles on a wall or a dummy
  // (nullptr: every particle's lanes launch).
  const int* fluid = nullptr;
  const int* fluid_count = nullptr;
};

__device__ __forceinline__ int list_neighbour(int, int stored) {
  return stored;
}
__device__ __forceinline__ int list_neighbour(int i, short stored) {
  return i + int(stored);
}

// Runs of buckets along x, each staged by one block (bucket_tiles.cuh): tile k is
// {row (y + ny z), first x, end x, 0} for k < *count; at most max_count of them.
struct DeviceTiles {
  const int4* tile = nullptr;
  const int* count = nullptr;
  int max_count = 0;
};

// The particles a pass of an engine with a thread per particle (thread, list) computes:
// a split stage's part (StagePart), those whose sent flag is `sent`; all where there
// are no flags.
struct ParticleSubset {
  const unsigned char* sent_flags = nullptr;
  bool sent = false;
  __device__ __forceinline__ bool includes(int i) const {
    return sent_flags == nullptr || (sent_flags[i] != 0) == sent;
  }
};

// Bucket ranges on the device: bucket b holds particles first[b] .. first[b]+count[b]-1;
// and, for the list engine, the neighbour list built from them.
struct DeviceBuckets {
  const int* first = nullptr;
  const int* count = nullptr;
  const int* sort_key = nullptr;  // each sorted particle's key (sort_key_of)
  int num_particles = 0;
  int num_buckets = 0;
  int stencil = 27;
  int nx = 1, ny = 1, nz = 1;  // the grid, x fastest
  // Where the particles are still at the sort's positions (a list build right after it):
  // each key's first particle (BucketSorter::slice_first) and the grid's placement, so
  // that a build walks only the slices of a row a particle's sphere reaches; nullptr
  // elsewhere (for_each_candidate_near then walks whole rows).
  const int* slice_first = nullptr;
  Vec3 origin;
  real inv_side = 1;
  MPS_HD int bucket_of_particle(int i) const {
    return int(unsigned(sort_key[i]) / unsigned(kSlicesPerBucket));
  }
  DeviceTiles tiles;
  DeviceList list;
  // The collision's own list (EngineEntry::collision_list); count is nullptr where there
  // is none, and the collision walks `list`.
  DeviceList collision_list;
  ParticleSubset subset;
};

// Bucket b's k-th neighbour (k < stencil: dx fastest, then dy, then dz, each -1..1), -1
// past the grid edge: computed from the grid rather than read from a table, which would
// take 108 bytes a bucket (about 25 a particle in a 3D tank).
__device__ __forceinline__ int neighbour_bucket(const DeviceBuckets& g, int b, int k) {
  const int ix = b % g.nx, iy = (b / g.nx) % g.ny, iz = b / (g.nx * g.ny);
  const int jx = ix + k % 3 - 1, jy = iy + (k / 3) % 3 - 1;
  const int jz = g.stencil == 27 ? iz + k / 9 - 1 : iz;
  const bool inside = jx >= 0 && jx < g.nx && jy >= 0 && jy < g.ny && jz >= 0 && jz < g.nz;
  return inside ? jx + g.nx * (jy + g.ny * jz) : -1;
}

struct EngineConfig {
  const char* name = "";  // the engine table's entry, for run.log
  Engine engine = Engine::kWarp;
  int block_size = 128;
  int list_batch = 4;        // list engine: entries loaded at a time (1, 4 or 8)
  bool list_compact = true;  // list engine: 16-bit offsets where they fit
  ListBuilder list_builder = kDefaultListBuilder;
  bool least_pressure_first = false;    // see EngineEntry
  int list_lanes = 1;                   // see EngineEntry
  bool collision_list = false;          // see EngineEntry
  bool list_interleaved = false;        // see EngineEntry
  bool collision_in_density = false;    // see EngineEntry
  bool least_pressure_running = false;  // see EngineEntry
  bool fluid_index = false;             // see EngineEntry
};

// Everything of the configuration that chooses a pass's kernels, in one number (a
// captured step replays only while it is the same).
inline int launch_variant(const EngineConfig& cfg) {
  return int(cfg.engine) +
         16 * (cfg.list_lanes +
               16 * (int(cfg.least_pressure_first) + 2 * int(cfg.collision_list) +
                     4 * int(cfg.list_interleaved) + 8 * int(cfg.collision_in_density) +
                     16 * int(cfg.least_pressure_running) + 32 * int(cfg.fluid_index)));
}

// Where the minimum form finds the least pressure in a first walk of the gradient pass:
// only an engine that gives each particle one thread can walk its neighbours twice.
inline bool finds_least_pressure_in_gradient(const EngineConfig& cfg) {
  return (cfg.engine == Engine::kList || cfg.engine == Engine::kThread) && cfg.least_pressure_first;
}

// Engines that keep the sort (and the list) between rebuilds, until a pair could have
// closed the skin; the others sort every step.
inline bool keeps_order(const EngineConfig& cfg) {
  return cfg.engine == Engine::kList || cfg.engine == Engine::kTile;
}

// Engines that read the bucket tiles (cut after each sort only for them: the cut is a
// tenth of a rebuild).
inline bool needs_tiles(const EngineConfig& cfg) {
  return cfg.engine == Engine::kTile ||
         (cfg.engine == Engine::kList && cfg.list_builder == ListBuilder::kTiles);
}

}  // namespace mps::cuda

// The GPU neighbour search as one component: the sort by bucket, the Verlet list and
// the decision when to rebuild them. The list engine keeps the order and the list
// while no two particles can have closed the skin since the last sort; every other
// engine sorts each step.
#pragma once

#include <cuda_runtime.h>

#include <memory>

#include "bucket_tiles.hpp"
#include "device_particles.hpp"
#include "neighbour/bucket_grid.hpp"
#include "neighbour_engines.cuh"
#include "neighbour_list.hpp"
#include "sort_by_bucket.hpp"
#include "stage_graph.hpp"

namespace mps::cuda {

class NeighbourSearch {
 public:
  NeighbourSearch(const BucketGrid& grid, double skin_fraction);
  // Sizes the sort for n particles; the next step sorts (new or reloaded state).
  void resize(int n);
  // A rebuild from a set into itself (one copy of the fields) gathers field by field
  // through `scratch`, room for n of the widest field; the caller keeps it allocated.
  void set_gather_scratch(void* scratch) { scratch_ = scratch; }

  // Whether the next step re-orders by bucket (an engine that does not keep the order:
  // every step).
  bool due(const EngineConfig& cfg) const { return !keeps_order(cfg) || rebuild_; }
  // A rebuild in three parts, so that a CUDA graph can hold the launches: prepare
  // allocates; launch_rebuild only enqueues the sort of `from` into `to`, the tiles and,
  // for the list engine, the list build (capturable); finish_rebuild records it and
  // completes the list (one host sync, and a rebuild where the capacity was short).
  void prepare_rebuild(int n, const EngineConfig& cfg);
  void launch_rebuild(DeviceParticles& from, DeviceParticles& to, int n, const EngineConfig& cfg,
                      cudaStream_t stream);
  void finish_rebuild(DeviceParticles& to, int n, const EngineConfig& cfg, cudaStream_t stream);
  // launch_rebuild's parts, in its order (each capturable; the benchmark times them one
  // by one): keys, sort and bucket ranges of `from`; the tiles of that sort; every field
  // of `from` into `to` in the sorted order; the list of `to` with the engine's builder.
  void sort(DeviceParticles& from, int n, cudaStream_t stream);
  void cut_tiles(cudaStream_t stream);
  void gather(DeviceParticles& from, DeviceParticles& to, int n, const EngineConfig& cfg,
              cudaStream_t stream);
  void launch_list(DeviceParticles& to, int n, const EngineConfig& cfg, cudaStream_t stream);
  // The list of `to` whole: grown and built again until it fits (synchronises).
  void build_list(DeviceParticles& to, int n, const EngineConfig& cfg, cudaStream_t stream);
  // What a captured rebuild depends on.
  StageGraph::Key rebuild_key(const DeviceParticles& from, int n, const EngineConfig& cfg) const;
  // The list of the current order for the engine (built if stale or of another form),
  // and the tiles if it reads them and the last rebuild did not cut them.
  void ensure_list(const ParticleView& p, const EngineConfig& cfg, cudaStream_t stream);
  // After a step: the largest displacement since the sort, the largest speed and the
  // coming dt decide whether the next step sorts.
  void plan(double max_displacement, double max_speed, double dt);
  // After a rebuild into `to` that ran inside the GPU's step loop (step_loop.hpp): records
  // it as finish_rebuild does, and grows the list and builds it again where it came out
  // short (list_short, from the loop's own check of the build).
  void rebuilt_on_device(bool list_short, DeviceParticles& to, int n, const EngineConfig& cfg,
                         cudaStream_t stream);
  double skin() const { return double(skin_); }
  void request_rebuild() { rebuild_ = true; }
  // A switch to the list engine needs the positions of a sort it made.
  void engine_changed(const EngineConfig& cfg);
  // The collision's short list of the pairs within `distance` plus the skin (the closest
  // they can have been at the last sort), built with the list; 0: none.
  void set_collision_distance(real distance);
  // The lists' interleave (DeviceList::lanes), from the next build.
  void set_list_lanes(int lanes);
  // Whether the list's builds also index the fluid (NeighbourList::set_fluid_index).
  void set_fluid_index(bool on);

  DeviceBuckets buckets(int n) const;
  // The same for a list build while the particles are at the sort's positions (right
  // after it, or after a short list's stop before the step's stages): with the slices'
  // starts, so that the build skips what the list's radius cannot reach.
  DeviceBuckets buckets_at_sort(int n) const;
  // Positions at the last sort (the displacement reduction), nullptr unless listed.
  const Vec4* reference_positions() const { return kept_ ? sorted_pos_.get() : nullptr; }
  const NeighbourList& list() const { return list_; }
  NeighbourList& list() { return list_; }
  long sort_count() const { return sort_count_; }
  // Counts resize() calls: the particle arrays may have moved (graphs key on it, since a
  // freed address can come back for a buffer of the same size).
  long layout() const { return layout_; }
  std::size_t bytes_per_particle(const EngineConfig& cfg) const;
  // Lists hold the particles within the bucket side.
  real list_radius() const { return real(grid_.side()); }

 private:
  static ParticleView sorted_view(DeviceParticles& to, int n);
  void record_rebuild(const EngineConfig& cfg);

  const BucketGrid& grid_;
  void* scratch_ = nullptr;
  real skin_;  // [m] the bucket side less the largest radius
  std::unique_ptr<BucketSorter> sorter_;
  BucketTiles tiles_;
  NeighbourList list_;
  DeviceBuffer<Vec4> sorted_pos_;
  bool rebuild_ = true, list_stale_ = true, kept_ = false, tiles_cut_ = false;
  long sort_count_ = 0;
  long layout_ = 0;
};

}  // namespace mps::cuda

#include "neighbour_search.hpp"

#include <stdexcept>
#include <vector>

#include "physics/time_step.hpp"

namespace mps::cuda {

NeighbourSearch::NeighbourSearch(const BucketGrid& grid, double skin_fraction)
    : grid_(grid), skin_(real(grid.side() * skin_fraction / (1 + skin_fraction))) {}

void NeighbourSearch::resize(int n) {
  ++layout_;
  sorter_ = std::make_unique<BucketSorter>(n, grid_.num_buckets());
  tiles_.resize(grid_.geometry(), n);
  sorted_pos_.resize(std::size_t(n));
  rebuild_ = true;
  kept_ = tiles_cut_ = false;
}

void NeighbourSearch::prepare_rebuild(int n, const EngineConfig& cfg) {
  if (cfg.engine == Engine::kList) list_.prepare(n, cfg.list_compact);
}

void NeighbourSearch::launch_rebuild(DeviceParticles& from, DeviceParticles& to, int n,
                                     const EngineConfig& cfg, cudaStream_t stream) {
  sort(from, n, stream);
  if (needs_tiles(cfg)) cut_tiles(stream);
  gather(from, to, n, cfg, stream);
  if (cfg.engine == Engine::kList) launch_list(to, n, cfg, stream);
}

void NeighbourSearch::sort(DeviceParticles& from, int n, cudaStream_t stream) {
  ParticleView keys;  // what the keys are computed from (inactive particles are marked)
  keys.pos = from.position.get();
  keys.type = from.type.get();
  keys.n = n;
  sorter_->sort(keys, grid_.geometry(), stream);
}

void NeighbourSearch::cut_tiles(cudaStream_t stream) {
  tiles_.cut(grid_.geometry(), sorter_->count(), stream);
  tiles_cut_ = true;
}

void NeighbourSearch::gather(DeviceParticles& from, DeviceParticles& to, int n,
                             const EngineConfig& cfg, cudaStream_t stream) {
  // An engine that keeps the order keeps the sorted positions too (the displacement check).
  Vec4* kept = keeps_order(cfg) ? sorted_pos_.get() : nullptr;
  if (&from != &to)
    return gather_by_order(sorter_->order(), n, from.pointers(), to.pointers(), to.pos4.get(), kept,
                           stream);
  if (scratch_ == nullptr) throw std::logic_error("a rebuild in place needs a scratch array");
  gather_in_place(sorter_->order(), n, from.pointers(), scratch_, from.pos4.get(), kept, stream);
}

void NeighbourSearch::launch_list(DeviceParticles& to, int n, const EngineConfig& cfg,
                                  cudaStream_t stream) {
  list_.launch(sorted_view(to, n), buckets_at_sort(n), list_radius(), cfg.list_builder, stream);
}

void NeighbourSearch::record_rebuild(const EngineConfig& cfg) {
  kept_ = keeps_order(cfg);
  rebuild_ = false;
  ++sort_count_;
  list_stale_ = cfg.engine != Engine::kList;
  tiles_cut_ = needs_tiles(cfg);  // a replayed graph leaves no other trace
}

void NeighbourSearch::finish_rebuild(DeviceParticles& to, int n, const EngineConfig& cfg,
                                     cudaStream_t stream) {
  record_rebuild(cfg);
  if (cfg.engine == Engine::kList && !list_.complete(n, stream)) build_list(to, n, cfg, stream);
}

void NeighbourSearch::build_list(DeviceParticles& to, int n, const EngineConfig& cfg,
                                 cudaStream_t stream) {
  list_.build(sorted_view(to, n), buckets_at_sort(n), list_radius(), cfg.list_compact,
              cfg.list_builder, stream);
}

StageGraph::Key NeighbourSearch::rebuild_key(const DeviceParticles& from, int n,
                                             const EngineConfig& cfg) const {
  const bool listed = cfg.engine == Engine::kList;
  // The engine and the list builder in one number: both choose the captured launches.
  const int launches =
      kListBuilders * (int(cfg.engine) + 16 * (list_.lanes() + 8 * int(list_.fluid_index()))) +
      int(cfg.list_builder);
  StageGraph::Key key{from.position.get(),
                      listed ? list_.entries() : nullptr,
                      n,
                      listed ? list_.capacity() : 0,
                      listed ? int(list_.compact()) : 0,
                      launches,
                      false,
                      layout_};
  if (listed) {
    key.near_list = list_.near_entries();
    key.near_capacity = list_.near_capacity();
  }
  return key;
}

void NeighbourSearch::set_collision_distance(real distance) {
  const real near = distance > 0 ? distance + skin_ : 0;
  if (near == list_.near_radius()) return;
  list_.set_near_radius(near);
  list_stale_ = true;  // built again with (or without) the short list before its next use
}

void NeighbourSearch::set_list_lanes(int lanes) {
  if (lanes == list_.lanes()) return;
  list_.set_lanes(lanes);
  list_stale_ = true;
}

void NeighbourSearch::set_fluid_index(bool on) {
  if (on == list_.fluid_index()) return;
  list_.set_fluid_index(on);
  list_stale_ = true;
}

ParticleView NeighbourSearch::sorted_view(DeviceParticles& to, int n) {
  ParticleView v;
  v.pos4 = to.pos4.get();
  v.n = n;
  return v;
}

void NeighbourSearch::ensure_list(const ParticleView& p, const EngineConfig& cfg,
                                  cudaStream_t stream) {
  if (needs_tiles(cfg) && !tiles_cut_) cut_tiles(stream);  // an engine that reads them now
  // Both builders list alike: a change of builder alone keeps the list.
  if (cfg.engine != Engine::kList || (!list_stale_ && list_.asked_compact() == cfg.list_compact))
    return;
  list_.build(p, buckets(p.n), list_radius(), cfg.list_compact, cfg.list_builder, stream);
  list_stale_ = false;
}

// With particle shifting the displacement is reduced after the shift, the step's last
// move, so it counts; the next step's own shift comes after its last neighbour pass and
// counts at its plan.
void NeighbourSearch::plan(double max_displacement, double max_speed, double dt) {
  if (rebuild_needed(max_displacement, max_speed, dt, double(skin_))) rebuild_ = true;
}

void NeighbourSearch::rebuilt_on_device(bool list_short, DeviceParticles& to, int n,
                                        const EngineConfig& cfg, cudaStream_t stream) {
  record_rebuild(cfg);
  if (list_short && !list_.complete(n, stream)) build_list(to, n, cfg, stream);
}

void NeighbourSearch::engine_changed(const EngineConfig& cfg) {
  if (keeps_order(cfg) && !kept_) rebuild_ = true;
}

DeviceBuckets NeighbourSearch::buckets(int n) const {
  DeviceBuckets g;
  g.first = sorter_->first();
  g.count = sorter_->count();
  g.sort_key = sorter_->sorted_keys();
  g.num_particles = n;
  g.num_buckets = grid_.num_buckets();
  g.stencil = grid_.stencil();
  g.nx = grid_.geometry().nx;
  g.ny = grid_.geometry().ny;
  g.nz = grid_.geometry().nz;
  g.tiles = tiles_.view();
  g.list = list_.view();
  g.collision_list = list_.near_view();
  return g;
}

DeviceBuckets NeighbourSearch::buckets_at_sort(int n) const {
  DeviceBuckets g = buckets(n);
  const GridGeometry& geometry = grid_.geometry();
  g.slice_first = sorter_->slice_first();
  g.origin = {geometry.origin_x, geometry.origin_y, geometry.origin_z};
  g.inv_side = geometry.inv_side;
  return g;
}

// The sort's keys, indices and temporary storage; an engine that keeps the order, the
// positions of the last sort; the list, a count and a first list of 32-bit entries.
std::size_t NeighbourSearch::bytes_per_particle(const EngineConfig& cfg) const {
  std::size_t bytes = 4 * sizeof(int) + 16;
  if (keeps_order(cfg)) bytes += sizeof(Vec4);
  if (cfg.engine == Engine::kList) bytes += (NeighbourList::kInitialCapacity + 1) * sizeof(int);
  if (cfg.engine == Engine::kList && cfg.collision_list)
    bytes += (NeighbourList::kInitialNearCapacity + 1) * sizeof(int);
  return bytes;
}

}  // namespace mps::cuda

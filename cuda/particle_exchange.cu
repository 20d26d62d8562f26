// A decomposed run's rebuild on the device (src/mpi/halo_exchange.cpp, HaloPath::kSlots):
// the particles bound for each peer are selected and packed into records here, and only
// those records cross to the host; removals and appends re-form the arrays on the device
// (the ping-pong side takes the result). The decisions are ExchangeBoxes', as on the host
// (solver/particle_exchange.cpp), so both backends exchange the same particles.
#include <thrust/binary_search.h>
#include <thrust/copy.h>
#include <thrust/execution_policy.h>
#include <thrust/iterator/counting_iterator.h>

#include <type_traits>

#include "cuda_backend.hpp"
#include "per_particle.cuh"
#include "physics/pair_terms.hpp"
#include "sort_by_bucket.hpp"

namespace mps::cuda {
namespace {

// Indices i in [0, n) for which keep(i), in order, into out; their count.
template <class Pred>
int select_indices(int n, int* out, Pred keep, cudaStream_t stream) {
  if (n == 0) return 0;
  const auto first = thrust::counting_iterator<int>(0);
  int* end = thrust::copy_if(thrust::cuda::par.on(stream), first, first + n, out, keep);
  return static_cast<int>(end - out);
}

// Particle index[m] as record m (the field list's order, as ParticleSet::pack).
void pack_records(DeviceFieldPtrs f, const int* index, int count, unsigned char* out,
                  cudaStream_t stream) {
  launch_per_particle(count, stream, "pack records", [=] __device__(int m) {
    const int i = index[m];
    unsigned char* to = out + std::size_t(m) * kParticleRecordBytes;
    for_each_field(
        [&](const char*, const auto* field) {
          const auto v = field[i];
          memcpy(to, &v, sizeof v);
          to += sizeof v;
        },
        f);
  });
}

// Record m into particle first + m; halo: a fluid copy typed kWall, body kFluidCopy.
void unpack_records(DeviceFieldPtrs f, int first, const unsigned char* in, int count, bool halo,
                    cudaStream_t stream) {
  launch_per_particle(count, stream, "unpack records", [=] __device__(int m) {
    const int i = first + m;
    const unsigned char* from = in + std::size_t(m) * kParticleRecordBytes;
    for_each_field(
        [&](const char*, auto* field) {
          std::remove_reference_t<decltype(field[0])> v;
          memcpy(&v, from, sizeof v);
          field[i] = v;
          from += sizeof v;
        },
        f);
    if (halo && is_fluid(f.type[i])) f.type[i] = kWall, f.body[i] = kFluidCopy;
  });
}

}  // namespace

PeerRecords CudaBackend::take_for_peers(ExchangeKind kind, const ExchangeBoxes& boxes) {
  const int count = n();
  ExchangeBoxes b = boxes;
  peer_boxes_d_.resize(std::size_t(boxes.peers));
  if (boxes.peers > 0) peer_boxes_d_.upload(boxes.peer, std::size_t(boxes.peers), stream_);
  b.peer = peer_boxes_d_.get();
  exchange_index_d_.resize(std::size_t(count));
  const Vec3* pos = arrays_[current_].position.get();
  const std::int8_t* type = arrays_[current_].type.get();
  const bool migrate = kind == ExchangeKind::kMigrate;
  PeerRecords out(std::size_t(boxes.peers));
  for (int k = 0; k < boxes.peers; ++k) {
    const int selected = select_indices(
        count, exchange_index_d_.get(),
        [=] __host__ __device__(int i) -> bool {
          if (!is_active(type[i])) return false;
          return migrate ? b.destination(pos[i]) == k : b.halo_copy_to(pos[i], k);
        },
        stream_);
    if (selected == 0) continue;
    records_d_.resize(std::max(records_d_.size(), std::size_t(selected) * kParticleRecordBytes));
    pack_records(arrays_[current_].pointers(), exchange_index_d_.get(), selected, records_d_.get(),
                 stream_);
    out[std::size_t(k)].resize(std::size_t(selected) * kParticleRecordBytes);
    records_d_.download(out[std::size_t(k)].data(), out[std::size_t(k)].size(), stream_);
    MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  }
  if (migrate)
    keep_only(select_indices(
        count, exchange_index_d_.get(),
        [=] __host__ __device__(int i) -> bool {
          return !is_active(type[i]) || b.destination(pos[i]) < 0;
        },
        stream_));
  return out;
}

void CudaBackend::remove_ids(const std::vector<std::int64_t>& sorted_ids) {
  if (sorted_ids.empty()) return;
  ids_d_.resize(sorted_ids.size());
  ids_d_.upload(sorted_ids.data(), sorted_ids.size(), stream_);
  const std::int64_t* ids = ids_d_.get();
  const long listed = long(sorted_ids.size());
  const std::int64_t* id = arrays_[current_].id.get();
  exchange_index_d_.resize(std::size_t(n()));
  keep_only(select_indices(
      n(), exchange_index_d_.get(),
      [=] __host__ __device__(int i) -> bool {
        return !thrust::binary_search(thrust::seq, ids, ids + listed, id[i]);
      },
      stream_));
}

void CudaBackend::add_records(ExchangeKind kind, const std::vector<unsigned char>& records) {
  const int added = int(records.size() / kParticleRecordBytes);
  if (added == 0) return;
  const int before = n(), after = before + added;
  DeviceParticles& from = arrays_[current_];
  DeviceParticles& to = arrays_[1 - current_];
  to.resize(std::size_t(after));
  for_each_field(
      [&](const char*, auto& d, const auto& s) { d.copy_from(s, std::size_t(before), stream_); },
      to, from);
  records_d_.resize(std::max(records_d_.size(), records.size()));
  records_d_.upload(records.data(), records.size(), stream_);
  unpack_records(to.pointers(), before, records_d_.get(), added, kind == ExchangeKind::kHalo,
                 stream_);
  current_ = 1 - current_;
  particles_resized(std::size_t(after));
}

// The first `kept` entries of exchange_index_d_ become the particles, in their order.
void CudaBackend::keep_only(int kept) {
  if (kept == n()) return;
  DeviceParticles& from = arrays_[current_];
  DeviceParticles& to = arrays_[1 - current_];
  to.resize(std::size_t(kept));
  gather_by_order(exchange_index_d_.get(), kept, from.pointers(), to.pointers(), to.pos4.get(),
                  nullptr, stream_);
  current_ = 1 - current_;
  particles_resized(std::size_t(kept));
}

// After the current side was re-formed with n particles: the other side (whose content
// the next sort overwrites), the scratch and the search follow, and the next step sorts.
void CudaBackend::particles_resized(std::size_t n) {
  arrays_[1 - current_].resize(n);
  accel_d_.resize(n);
  min_pressure_d_.resize(n);
  host_accel_.assign(n, Vec3{});
  host_min_pressure_.assign(n, real(0));
  host_.resize(n);  // staging only: host_particles() downloads before anyone reads it
  search_.resize(int(n));
  pack_points(device_view(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

}  // namespace mps::cuda

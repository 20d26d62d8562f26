// Per step on the GPU: each particle's key (bucket and x slice, sort_key_of), a stable CUB
// radix sort by it (the CPU's counting sort gives the same order), and the buckets' and
// slices' particle ranges.
#pragma once

#include <cuda_runtime.h>

#include "device_buffer.hpp"
#include "device_particles.hpp"
#include "neighbour/bucket_grid.hpp"
#include "physics/particle_view.hpp"

namespace mps::cuda {

class BucketSorter {
 public:
  BucketSorter(int num_particles, int num_buckets);
  // Keys from positions (inactive and out-of-grid particles get the sentinel bucket
  // num_buckets and are marked inactive), sort, ranges. Afterwards order()[new] = old.
  void sort(const ParticleView& p, const GridGeometry& g, cudaStream_t stream);
  const int* order() const { return index_out_.get(); }
  // Each sorted particle's key (sort_key_of: bucket * kSlicesPerBucket + x slice).
  const int* sorted_keys() const { return keys_out_.get(); }
  // Ranges of buckets 0..num_buckets; the last one holds the inactive particles.
  const int* first() const { return first_.get(); }
  const int* count() const { return count_.get(); }
  // Where each key's particles start: key k's at slice_first()[k], k up to the inactive
  // particles' num_buckets * kSlicesPerBucket.
  const int* slice_first() const { return slice_first_.get(); }

 private:
  int n_, num_buckets_, end_bit_;
  DeviceBuffer<int> keys_, keys_out_, index_, index_out_, first_, count_, slice_first_;
  DeviceBuffer<unsigned char> temp_;
  std::size_t temp_bytes_ = 0;
};

// Fills the packed position + type records from pos and type (after uploads).
void pack_points(const ParticleView& p, cudaStream_t stream);

// Every field moves with the sort: to[k] = from[order[k]], and to_pos4 from the result;
// kept_pos4 (unless nullptr) gets a copy of to_pos4 in the same pass.
void gather_by_order(const int* order, int n, DeviceFieldPtrs from, DeviceFieldPtrs to,
                     Vec4* to_pos4, Vec4* kept_pos4, cudaStream_t stream);
// The same with one copy of the fields: each is gathered into `scratch` (room for n of the
// widest field) and copied back, one field at a time.
void gather_in_place(const int* order, int n, DeviceFieldPtrs fields, void* scratch, Vec4* pos4,
                     Vec4* kept_pos4, cudaStream_t stream);

}  // namespace mps::cuda

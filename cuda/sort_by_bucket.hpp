// Per step on the GPU: bucket number per particle, a stable CUB radix sort by bucket
// (the CPU's counting sort gives the same order), and the buckets' particle ranges.
#pragma once

#include <cuda_runtime.h>

#include "device_buffer.hpp"
#include "mps/bucket_grid.hpp"
#include "mps/particle_view.hpp"

namespace mps::cuda {

class BucketSorter {
 public:
  BucketSorter(int num_particles, int num_buckets);
  // Keys from positions (inactive and out-of-grid particles get the sentinel bucket
  // num_buckets and are marked inactive), sort, ranges. Afterwards order()[new] = old.
  void sort(const ParticleView& p, const GridGeometry& g, cudaStream_t stream);
  const int* order() const { return index_out_.get(); }
  const int* sorted_keys() const { return keys_out_.get(); }
  // Ranges of buckets 0..num_buckets; the last one holds the inactive particles.
  const int* first() const { return first_.get(); }
  const int* count() const { return count_.get(); }

 private:
  int n_, num_buckets_, end_bit_;
  DeviceBuffer<int> keys_, keys_out_, index_, index_out_, first_, count_;
  DeviceBuffer<unsigned char> temp_;
  std::size_t temp_bytes_ = 0;
};

// The particle fields that move with the sort (the number density is recomputed before
// it is read; the pressure moves so that a neighbour pass may run on any given state).
struct SortedFields {
  Vec3* pos;
  Vec3* vel;
  real* pressure;
  std::int8_t* type;
  std::int64_t* id;
  Vec4* pos4;  // written from pos and type
};
// Fills the packed position + type records from pos and type (after uploads).
void pack_points(const ParticleView& p, cudaStream_t stream);

void gather_by_order(const int* order, int n, SortedFields from, SortedFields to,
                     cudaStream_t stream);

}  // namespace mps::cuda

#include "neighbour_list.hpp"

#include "physics/pair_terms.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 128;

__device__ __forceinline__ void store(int* entry, int, int j, int*) {
  *entry = j;
}
// Compact entries: the offset j - i; one that does not fit 16 bits is flagged.
__device__ __forceinline__ void store(short* entry, int i, int j, int* too_far) {
  const int offset = j - i;
  if (offset < -32768 || offset > 32767) *too_far = 1;
  *entry = short(offset);
}

// One thread per particle over the 9 row ranges of its buckets, as the thread engine;
// entries past the capacity are counted, not written. All lanes reach the warp's
// max-reduction, so the block size is a multiple of 32 and nothing returns early.
// stats[0]: the largest count; stats[1]: an offset did not fit the compact entry.
template <class Entry>
__global__ void build_list_kernel(const Vec4* pos4, DeviceBuckets g, real radius2, int capacity,
                                  int* count, Entry* entries, int* stats) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  int found = 0;
  const int b = i < g.num_particles ? g.bucket_of_particle[i] : g.num_buckets;
  if (b < g.num_buckets) {  // the sentinel bucket holds the inactive particles
    int row_begin[9], row_end[9];
    row_ranges(g, b, row_begin, row_end);
    const Vec4 self = pos4[i];
    Entry* slot = entries + i;
#pragma unroll
    for (int r = 0; r < 9; ++r)
      for (int j = row_begin[r]; j < row_end[r]; ++j) {
        const Vec4 o = pos4[j];
        const real dx = o.x - self.x, dy = o.y - self.y, dz = o.z - self.z;
        if (j == i || dx * dx + dy * dy + dz * dz >= radius2) continue;
        if (found < capacity) store(slot + std::size_t(found) * g.num_particles, i, j, stats + 1);
        ++found;
      }
  }
  if (i < g.num_particles) count[i] = found;
  const int warp_max = __reduce_max_sync(0xffffffffu, found);
  if ((threadIdx.x & 31) == 0 && warp_max > 0) atomicMax(stats, warp_max);
}

}  // namespace

NeighbourList::NeighbourList() {
  MPS_CUDA_CHECK(cudaMallocHost(&h_stats_, 2 * sizeof(int)));
  stats_.resize(2);
}

NeighbourList::~NeighbourList() {
  cudaFreeHost(h_stats_);
}

DeviceList NeighbourList::view() const {
  return {count_.get(), compact_ ? nullptr : index_.get(), compact_ ? offset_.get() : nullptr,
          pitch_};
}

void NeighbourList::build(const ParticleView& p, const DeviceBuckets& g, real radius, bool compact,
                          cudaStream_t stream) {
  const int n = g.num_particles;
  pitch_ = n;
  compact_ = asked_compact_ = compact;
  count_.resize(std::size_t(n));
  if (n == 0) return;
  for (;;) {
    const std::size_t size = std::size_t(capacity_) * std::size_t(n);
    // Only the form in use holds memory.
    index_.resize(compact_ ? 0 : size);
    offset_.resize(compact_ ? size : 0);
    MPS_CUDA_CHECK(cudaMemsetAsync(stats_.get(), 0, 2 * sizeof(int), stream));
    const int grid = (n + kBlock - 1) / kBlock;
    if (compact_)
      build_list_kernel<<<grid, kBlock, 0, stream>>>(p.pos4, g, radius * radius, capacity_,
                                                     count_.get(), offset_.get(), stats_.get());
    else
      build_list_kernel<<<grid, kBlock, 0, stream>>>(p.pos4, g, radius * radius, capacity_,
                                                     count_.get(), index_.get(), stats_.get());
    MPS_CUDA_LAUNCHED("neighbour list");
    stats_.download(h_stats_, 2, stream);
    MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
    const bool too_far = compact_ && h_stats_[1] != 0;
    if (h_stats_[0] <= capacity_ && !too_far) return;
    if (too_far) compact_ = false;  // this set's neighbours lie too far apart in memory
    if (h_stats_[0] > capacity_)
      capacity_ = (h_stats_[0] * 5 / 4 + 31) / 32 * 32;  // headroom for compression
  }
}

}  // namespace mps::cuda

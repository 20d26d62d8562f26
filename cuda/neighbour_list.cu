#include "neighbour_list.hpp"

#include "mps/pair_terms.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 128;

// One thread per particle over the 9 row ranges of its buckets, as the thread engine;
// entries past the capacity are counted, not written. All lanes reach the warp's
// max-reduction, so the block size is a multiple of 32 and nothing returns early.
__global__ void build_list_kernel(const Vec4* pos4, DeviceBuckets g, real radius2, int capacity,
                                  int* count, int* index, int* max_count) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  int found = 0;
  const int b = i < g.num_particles ? g.bucket_of_particle[i] : g.num_buckets;
  if (b < g.num_buckets) {  // the sentinel bucket holds the inactive particles
    int row_begin[9], row_end[9];
    row_ranges(g, b, row_begin, row_end);
    const Vec4 self = pos4[i];
    int* slot = index + i;
#pragma unroll
    for (int r = 0; r < 9; ++r)
      for (int j = row_begin[r]; j < row_end[r]; ++j) {
        const Vec4 o = pos4[j];
        const real dx = o.x - self.x, dy = o.y - self.y, dz = o.z - self.z;
        if (j == i || dx * dx + dy * dy + dz * dz >= radius2) continue;
        if (found < capacity) slot[std::size_t(found) * g.num_particles] = j;
        ++found;
      }
  }
  if (i < g.num_particles) count[i] = found;
  const int warp_max = __reduce_max_sync(0xffffffffu, found);
  if ((threadIdx.x & 31) == 0 && warp_max > 0) atomicMax(max_count, warp_max);
}

}  // namespace

NeighbourList::NeighbourList() {
  MPS_CUDA_CHECK(cudaMallocHost(&h_max_count_, sizeof(int)));
  max_count_.resize(1);
}

NeighbourList::~NeighbourList() {
  cudaFreeHost(h_max_count_);
}

void NeighbourList::build(const ParticleView& p, const DeviceBuckets& g, real radius,
                          cudaStream_t stream) {
  const int n = g.num_particles;
  pitch_ = n;
  count_.resize(std::size_t(n));
  if (n == 0) return;
  for (;;) {
    index_.resize(std::size_t(capacity_) * std::size_t(n));
    MPS_CUDA_CHECK(cudaMemsetAsync(max_count_.get(), 0, sizeof(int), stream));
    build_list_kernel<<<(n + kBlock - 1) / kBlock, kBlock, 0, stream>>>(
        p.pos4, g, radius * radius, capacity_, count_.get(), index_.get(), max_count_.get());
    MPS_CUDA_LAUNCHED("neighbour list");
    max_count_.download(h_max_count_, 1, stream);
    MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
    if (*h_max_count_ <= capacity_) return;
    capacity_ = (*h_max_count_ * 5 / 4 + 31) / 32 * 32;  // headroom for compression
  }
}

}  // namespace mps::cuda

#include "neighbour_list.hpp"

#include "bucket_rows.cuh"
#include "physics/pair_terms.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 128;
// Shared memory a block may take without opting in (the staged builder's limit): 128
// threads x 128 16-bit entries = 32 KiB fits, the 32-bit form at that capacity does not.
constexpr std::size_t kStagingLimit = 48 * 1024;

__device__ __forceinline__ void store(int* entry, int, int j, int*) {
  *entry = j;
}
// Compact entries: the offset j - i; one that does not fit 16 bits is flagged.
__device__ __forceinline__ void store(short* entry, int i, int j, int* too_far) {
  const int offset = j - i;
  if (offset < -32768 || offset > 32767) *too_far = 1;
  *entry = short(offset);
}

// Appends candidate j of particle i (at self) to i's list when within the radius;
// entries past the capacity are counted, not written. Both builders go through it, so
// they list alike.
template <class Entry>
struct ListAppend {
  Entry* entries;
  int pitch, capacity;
  real radius2;
  int* too_far;
  bool dummies;  // whether dummy particles get lists (needs_neighbours)
  // Whether the particle at self (its type in w) gets a list.
  __device__ __forceinline__ bool lists(const Vec4& self) const {
    const auto type = static_cast<std::int8_t>(self.w);
    return has_own_density(type) || (dummies && type == kDummy);
  }
  // Into i's list in place: entries[i + k pitch].
  __device__ __forceinline__ void operator()(int i, const Vec4& self, int j, const Vec4& o,
                                             int& found) const {
    to(entries + i, pitch, i, self, j, o, found);
  }
  // Into a list whose k-th entry is first[k stride] (a block's staging in shared memory).
  __device__ __forceinline__ void to(Entry* first, int stride, int i, const Vec4& self, int j,
                                     const Vec4& o, int& found) const {
    const real dx = o.x - self.x, dy = o.y - self.y, dz = o.z - self.z;
    if (j == i || dx * dx + dy * dy + dz * dz >= radius2) return;
    if (found < capacity) store(first + std::size_t(found) * stride, i, j, too_far);
    ++found;
  }
};

// stats[0]: the largest count. Every lane of the warp must call it.
__device__ __forceinline__ void record_most(int most, int* stats) {
  const int warp_max = __reduce_max_sync(0xffffffffu, most);
  if ((threadIdx.x & 31) == 0 && warp_max > 0) atomicMax(stats, warp_max);
}

// One thread per particle over the rows of its 27 buckets (bucket_rows.cuh), the
// thread engine's walk: consecutive threads share a bucket and so load the same
// candidates (broadcasts from L1). Inactive particles (the sentinel bucket) list nothing.
// Particle i's walk, add(self, j, o, found) per candidate; writes and returns its count
// (0 past the end, for inactive particles and for those no stage sums for). Both thread
// builders walk through it.
template <class Entry, class Add>
__device__ __forceinline__ int walk_particle(const Vec4* pos4, const DeviceBuckets& g,
                                             const ListAppend<Entry>& append, int i, int* count,
                                             Add add) {
  int found = 0;
  if (i >= g.num_particles) return found;
  const int b = g.bucket_of_particle[i];
  const Vec4 self = pos4[i];
  if (b < g.num_buckets && append.lists(self))
    for_each_candidate(g, b, [&](int j) { add(self, j, pos4[j], found); });
  count[i] = found;
  return found;
}

template <class Entry>
__global__ void build_list_by_threads_kernel(const Vec4* pos4, DeviceBuckets g,
                                             ListAppend<Entry> append, int* count, int* stats) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  const int found = walk_particle(
      pos4, g, append, i, count,
      [&](const Vec4& self, int j, const Vec4& o, int& hits) { append(i, self, j, o, hits); });
  record_most(found, stats);
}

// The thread builder with each block's lists staged in shared memory (entry k of thread
// t at staged[k blockDim + t]) and written out row by row afterwards: the walk's hits
// come at different k on different threads, so storing them in place scatters one short
// store per entry over n-strided rows; written out by k, a warp's stores are one
// contiguous run. Needs blockDim x capacity entries of shared memory (kStagingLimit);
// built without it otherwise. Engine list-staged: no faster than in place on an H100
// (6.18 s against 6.18 s over the full dam break, profiling/RESULTS.md).
template <class Entry>
__global__ void build_list_by_threads_staged_kernel(const Vec4* pos4, DeviceBuckets g,
                                                    ListAppend<Entry> append, int* count,
                                                    int* stats) {
  extern __shared__ __align__(16) unsigned char staging_bytes[];
  Entry* staged = reinterpret_cast<Entry*>(staging_bytes);
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  const int found = walk_particle(
      pos4, g, append, i, count, [&](const Vec4& self, int j, const Vec4& o, int& hits) {
        append.to(staged + threadIdx.x, int(blockDim.x), i, self, j, o, hits);
      });
  const int kept = min(found, append.capacity);
  for (int k = 0; k < kept; ++k)
    append.entries[i + std::size_t(k) * append.pitch] = staged[k * blockDim.x + threadIdx.x];
  record_most(found, stats);
}

// One block per bucket tile (bucket_tiles.cuh): the tile's 9 neighbour rows of
// positions staged in shared memory, then each of its particles sweeps its 27 buckets
// there in the thread engine's order. No tile owns the inactive particles: their count
// is cleared before. Every lane reaches the warp's max-reduction (no early return but
// the block's).
template <class Entry>
__global__ void build_list_by_tiles_kernel(const Vec4* pos4, DeviceBuckets g,
                                           ListAppend<Entry> append, int* count, int* stats) {
  extern __shared__ Vec4 staged[];
  __shared__ TileLayout t;
  plan_tile(g, t);
  if (t.own_end == t.own_begin) return;  // uniform over the block
  int most = 0, found = 0, self_index = 0;
  Vec4 self{};
  sweep_tile(
      t, g, staged, [&](int j) { return pos4[j]; },
      [&](int i) {
        self = pos4[i];
        self_index = i;
        found = 0;
        return append.lists(self);
      },
      [&](int j, const Vec4& o) { append(self_index, self, j, o, found); },
      [&](int i) {
        count[i] = found;
        most = max(most, found);
      });
  record_most(most, stats);
}

template <class Entry>
void launch_builder(ListBuilder builder, const Vec4* pos4, const DeviceBuckets& g,
                    ListAppend<Entry> append, int* count, int* stats, cudaStream_t stream) {
  const int n = g.num_particles;
  if (builder == ListBuilder::kTiles) {
    MPS_CUDA_CHECK(cudaMemsetAsync(count, 0, std::size_t(n) * sizeof(int), stream));
    build_list_by_tiles_kernel<<<g.tiles.max_count, kBlock, tile_staging_bytes<Vec4>(), stream>>>(
        pos4, g, append, count, stats);
  } else if (const std::size_t staging = std::size_t(kBlock) * append.capacity * sizeof(Entry);
             builder == ListBuilder::kStagedThreads && staging <= kStagingLimit) {
    build_list_by_threads_staged_kernel<<<(n + kBlock - 1) / kBlock, kBlock, staging, stream>>>(
        pos4, g, append, count, stats);
  } else {  // lists too long to stage in the default 48 KiB: stored in place
    build_list_by_threads_kernel<<<(n + kBlock - 1) / kBlock, kBlock, 0, stream>>>(pos4, g, append,
                                                                                   count, stats);
  }
  MPS_CUDA_LAUNCHED("neighbour list");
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

void NeighbourList::prepare(int n, bool compact) {
  pitch_ = n;
  if (compact != asked_compact_) compact_ = compact;  // a new request: try the compact form
  asked_compact_ = compact;
  count_.resize(std::size_t(n));
  const std::size_t size = std::size_t(capacity_) * std::size_t(n);
  // Only the form in use holds memory.
  index_.resize(compact_ ? 0 : size);
  offset_.resize(compact_ ? size : 0);
}

void NeighbourList::launch(const ParticleView& p, const DeviceBuckets& g, real radius,
                           ListBuilder builder, cudaStream_t stream) {
  const int n = g.num_particles;
  if (n == 0) return;
  MPS_CUDA_CHECK(cudaMemsetAsync(stats_.get(), 0, 2 * sizeof(int), stream));
  const real radius2 = radius * radius;
  if (compact_)
    launch_builder(
        builder, p.pos4, g,
        ListAppend<short>{offset_.get(), n, capacity_, radius2, stats_.get() + 1, dummies_},
        count_.get(), stats_.get(), stream);
  else
    launch_builder(builder, p.pos4, g,
                   ListAppend<int>{index_.get(), n, capacity_, radius2, stats_.get() + 1, dummies_},
                   count_.get(), stats_.get(), stream);
  stats_.download(h_stats_, 2, stream);
}

bool NeighbourList::complete(int n, cudaStream_t stream) {
  if (n == 0) return true;
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
  const bool too_far = compact_ && h_stats_[1] != 0;
  if (h_stats_[0] <= capacity_ && !too_far) return true;
  if (too_far) compact_ = false;  // this set's neighbours lie too far apart in memory
  if (h_stats_[0] > capacity_)
    capacity_ = (h_stats_[0] * 5 / 4 + 31) / 32 * 32;  // headroom for compression
  return false;
}

void NeighbourList::build(const ParticleView& p, const DeviceBuckets& g, real radius, bool compact,
                          ListBuilder builder, cudaStream_t stream) {
  prepare(g.num_particles, compact);
  for (;;) {
    launch(p, g, radius, builder, stream);
    if (complete(g.num_particles, stream)) return;
    prepare(g.num_particles, compact);
  }
}

}  // namespace mps::cuda

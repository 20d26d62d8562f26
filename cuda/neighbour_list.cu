#include "neighbour_list.hpp"

#include <thrust/iterator/counting_iterator.h>

#include <cub/device/device_select.cuh>
#include <stdexcept>

#include "bucket_rows.cuh"
#include "physics/pair_terms.hpp"

namespace mps::cuda {
namespace {

constexpr int kBlock = 128;
// Shared memory a block may take without opting in (the staged builder's limit): 128
// threads x (128 + 32) 16-bit entries = 40 KiB fits, the 32-bit form at that capacity does
// not.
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

// Four consecutive entries of one list in registers, stored together: interleaved by 4
// (list_slot), entries 4m .. 4m + 3 of a particle are contiguous, so one 8- or 16-byte
// store replaces four short ones scattered over the warp's rows.
template <class Entry>
struct EntryChunk;
template <>
struct EntryChunk<short> {
  unsigned long long bits = 0;
  __device__ __forceinline__ void set(int k, short e) {
    bits |= static_cast<unsigned long long>(static_cast<unsigned short>(e)) << (16 * k);
  }
  __device__ __forceinline__ void store_at(short* first) {
    *reinterpret_cast<unsigned long long*>(first) = bits;
    bits = 0;
  }
};
template <>
struct EntryChunk<int> {
  int4 v{0, 0, 0, 0};
  __device__ __forceinline__ void set(int k, int e) {
    v.x = k == 0 ? e : v.x;
    v.y = k == 1 ? e : v.y;
    v.z = k == 2 ? e : v.z;
    v.w = k == 3 ? e : v.w;
  }
  __device__ __forceinline__ void store_at(int* first) {
    *reinterpret_cast<int4*>(first) = v;
    v = int4{0, 0, 0, 0};
  }
};

// Appends candidate j of particle i (at self) to i's list when within the radius;
// entries past the capacity are counted, not written. A list's count is kept within its
// capacity (the largest count, in the build's statistics, tells that it is short), so
// that no pass can read past the entries. Every builder goes through it, so they list
// alike.
template <class Entry>
struct ListAppend {
  Entry* entries;
  int pitch, lanes, capacity;  // entry k of particle i at list_slot(pitch, lanes, i, k)
  real radius2;
  int* too_far;
  bool dummies;  // whether dummy particles get lists (needs_neighbours)
  // The short list within near_radius2 (NeighbourList::set_near_radius), in place with the
  // same pitch; entries nullptr: none.
  Entry* near_entries = nullptr;
  int near_capacity = 0;
  real near_radius2 = 0;
  // Whether the particle at self (its type in w) gets a list.
  __device__ __forceinline__ bool lists(const Vec4& self) const {
    const auto type = static_cast<std::int8_t>(self.w);
    return has_own_density(type) || (dummies && type == kDummy);
  }
  // Into i's list in place.
  __device__ __forceinline__ void operator()(int i, const Vec4& self, int j, const Vec4& o,
                                             int& found) const {
    if (lists_of(i, self, j, o) & kInList) put(entries, capacity, i, j, found);
  }
  // Into i's list and its short list in place (near_found counts the short list's).
  __device__ __forceinline__ void operator()(int i, const Vec4& self, int j, const Vec4& o,
                                             int& found, int& near_found) const {
    const int in = lists_of(i, self, j, o);
    if (in & kInList) put(entries, capacity, i, j, found);
    if (in & kInNearList) put(near_entries, near_capacity, i, j, near_found);
  }
  // Entry `found` of a list whose k-th entry is first[k stride] (a block's staging in
  // shared memory), if within `cap`.
  __device__ __forceinline__ void stage(Entry* first, int stride, int cap, int i, int j,
                                        int& found) const {
    if (found < cap) store(first + std::size_t(found) * stride, i, j, too_far);
    ++found;
  }
  // The first `kept` staged entries (entry k at staged[k stride]) into i's list (or short
  // list) in `base`. Interleaved by 4, entries 4m .. 4m + 3 are contiguous: one vector
  // store each, so that a warp's stores are one contiguous run.
  __device__ __forceinline__ void flush(Entry* base, const Entry* staged, int stride, int cap,
                                        int i, int kept) const {
    using Four = std::conditional_t<std::is_same_v<Entry, short>, short4, int4>;
    if (!by_fours(cap)) {
      for (int k = 0; k < kept; ++k) base[list_slot(pitch, lanes, i, k)] = staged[k * stride];
      return;
    }
    const auto at = [&](int k) { return k < kept ? staged[k * stride] : Entry(0); };
    for (int k = 0; k < kept; k += 4)
      *reinterpret_cast<Four*>(base + list_slot(pitch, lanes, i, k)) =
          Four{at(k), at(k + 1), at(k + 2), at(k + 3)};
  }
  // Which of i's lists candidate j (at o) belongs in: kInList, with kInNearList too where
  // it is within the short list's radius; 0: neither.
  static constexpr int kInList = 1, kInNearList = 2;
  __device__ __forceinline__ int lists_of(int i, const Vec4& self, int j, const Vec4& o) const {
    const real r2 = distance2(self, o);
    if (j == i || r2 >= radius2) return 0;
    return r2 < near_radius2 ? kInList | kInNearList : kInList;
  }
  // j as entry `slot` of i's list (or short list), if within its capacity.
  __device__ __forceinline__ void put_at(int i, int slot, int j) const {
    put(entries, capacity, i, j, slot);
  }
  __device__ __forceinline__ void put_near_at(int i, int slot, int j) const {
    put(near_entries, near_capacity, i, j, slot);
  }
  // Entry k of i's list.
  __device__ __forceinline__ Entry& at(int i, int k) const {
    return entries[list_slot(pitch, lanes, i, k)];
  }

  __device__ __forceinline__ static real distance2(const Vec4& self, const Vec4& o) {
    const real dx = o.x - self.x, dy = o.y - self.y, dz = o.z - self.z;
    return dx * dx + dy * dy + dz * dz;
  }
  // Whether a list of capacity cap is stored by fours: interleaved by 4, whole chunks.
  __device__ __forceinline__ bool by_fours(int cap) const { return lanes == 4 && cap % 4 == 0; }
  // Whether the in-place builders store by chunks of four (put_chunked).
  __device__ __forceinline__ bool chunked() const {
    return by_fours(capacity) && by_fours(near_capacity);
  }
  // put through `chunk`, stored when it holds entries 4m .. 4m + 3; finish_chunk stores the
  // last, part-filled one.
  __device__ __forceinline__ void put_chunked(Entry* base, int cap, EntryChunk<Entry>& chunk, int i,
                                              int j, int& found) const {
    if (found < cap) {
      Entry e;
      store(&e, i, j, too_far);
      chunk.set(found & 3, e);
      if ((found & 3) == 3) chunk.store_at(base + list_slot(pitch, lanes, i, found & ~3));
    }
    ++found;
  }
  __device__ __forceinline__ void finish_chunk(Entry* base, int cap, EntryChunk<Entry>& chunk,
                                               int i, int found) const {
    const int kept = min(found, cap);
    if ((kept & 3) != 0) chunk.store_at(base + list_slot(pitch, lanes, i, kept & ~3));
  }

 private:
  // Entry `found` of i's list (or short list) in `base`, if within `cap`.
  __device__ __forceinline__ void put(Entry* base, int cap, int i, int j, int& found) const {
    if (found < cap) store(base + list_slot(pitch, lanes, i, found), i, j, too_far);
    ++found;
  }
};

// stats[0]: the largest count. Every lane of the warp must call it.
__device__ __forceinline__ void record_most(int most, int* stats) {
  const int warp_max = __reduce_max_sync(0xffffffffu, most);
  if ((threadIdx.x & 31) == 0 && warp_max > 0) atomicMax(stats, warp_max);
}

// One thread per particle over the rows of its 27 buckets (bucket_rows.cuh), the
// thread engine's walk, of each row only the slices within the list's radius where the
// build follows its sort (for_each_candidate_near): consecutive threads share a bucket
// and so load the same candidates (broadcasts from L1). Inactive particles (the sentinel bucket)
// list nothing. Particle i's walk, add(self, j, o, found) per candidate; writes and returns its
// count (0 past the end, for inactive particles and for those no stage sums for). Both thread
// builders walk through it.
template <class Entry, class Add>
__device__ __forceinline__ int walk_particle(const Vec4* pos4, const DeviceBuckets& g,
                                             const ListAppend<Entry>& append, int i, int* count,
                                             Add add) {
  int found = 0;
  if (i >= g.num_particles) return found;
  const int b = g.bucket_of_particle(i);
  const Vec4 self = pos4[i];
  if (b < g.num_buckets && append.lists(self))
    for_each_candidate_near(g, b, self, [&](int j) { add(self, j, pos4[j], found); });
  count[i] = min(found, append.capacity);
  return found;
}

// kNear: with the short list (near_count, stats[2] its largest count). Into lists
// interleaved by 4, the entries go by chunks of four (ListAppend::put_chunked): 0.271 ms a
// build at 225k against 0.356 entry by entry (the default's builder where the particles
// fill the GPU; profiling/RESULTS.md, seventeenth session).
template <class Entry, bool kNear>
__global__ void build_list_by_threads_kernel(const Vec4* pos4, DeviceBuckets g,
                                             ListAppend<Entry> append, int* count, int* near_count,
                                             int* stats) {
  using Append = ListAppend<Entry>;
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  int near_found = 0, found = 0;
  if (append.chunked()) {
    EntryChunk<Entry> chunk, near_chunk;
    found = walk_particle(
        pos4, g, append, i, count, [&](const Vec4& self, int j, const Vec4& o, int& hits) {
          const int in = append.lists_of(i, self, j, o);
          if (in & Append::kInList)
            append.put_chunked(append.entries, append.capacity, chunk, i, j, hits);
          if (kNear && (in & Append::kInNearList))
            append.put_chunked(append.near_entries, append.near_capacity, near_chunk, i, j,
                               near_found);
        });
    append.finish_chunk(append.entries, append.capacity, chunk, i, found);
    if constexpr (kNear)
      append.finish_chunk(append.near_entries, append.near_capacity, near_chunk, i, near_found);
  } else {
    found = walk_particle(pos4, g, append, i, count,
                          [&](const Vec4& self, int j, const Vec4& o, int& hits) {
                            if constexpr (kNear)
                              append(i, self, j, o, hits, near_found);
                            else
                              append(i, self, j, o, hits);
                          });
  }
  record_most(found, stats);
  if constexpr (kNear) {
    if (i < g.num_particles) near_count[i] = min(near_found, append.near_capacity);
    record_most(near_found, stats + 2);
  }
}

constexpr int kRowLanes = 8;  // the rows builder's lanes per particle (16 was slower)

// The exclusive prefix sum of v over the kLanes lanes of this lane's group (lane: its
// index there); total: the group's sum. Every lane of the warp calls it.
template <int kLanes>
__device__ __forceinline__ int group_exclusive_sum(int v, int lane, int& total) {
  int inclusive = v;
#pragma unroll
  for (int d = 1; d < kLanes; d *= 2) {
    const int below = __shfl_up_sync(0xffffffffu, inclusive, d, kLanes);
    if (lane >= d) inclusive += below;
  }
  total = __shfl_sync(0xffffffffu, inclusive, kLanes - 1, kLanes);
  return inclusive - v;
}

// kLanes lanes per particle (kRowLanes), lane l walking rows l, l + kLanes, ... of the
// particle's 9 (2D: 3), each only as far as the list's radius reaches after a sort
// (near_row_range): its candidates are tested kLanes-fold in parallel. The threads
// builder walks all 27 buckets in one thread, so a case of a few ten thousand particles
// keeps a few percent of the GPU's lanes busy. The lists keep the threads builder's
// order: a row's hits go after those of the rows before it (a scan of the lanes'
// counts). A lane keeps its row's first 64 candidates' verdicts as bits and writes those
// hits without loading the candidates again; a longer row is walked again past them.
template <class Entry, bool kNear, int kLanes>
__global__ void build_list_by_rows_kernel(const Vec4* pos4, DeviceBuckets g,
                                          ListAppend<Entry> append, int* count, int* near_count,
                                          int* stats) {
  using Append = ListAppend<Entry>;
  const int t = int(blockIdx.x * blockDim.x + threadIdx.x);
  const int i = t / kLanes, lane = t % kLanes;
  const bool exists = i < g.num_particles;
  const int b = exists ? g.bucket_of_particle(i) : g.num_buckets;
  const Vec4 self = exists ? pos4[i] : Vec4{};
  const bool listed = b < g.num_buckets && append.lists(self);
  const BucketPlace place = place_in_bucket(g, listed ? b : 0, self);
  const int rows = g.stencil / 3;
  int found = 0, near_found = 0;  // the earlier passes' hits, alike on the group's lanes
  for (int first_row = 0; first_row < 9; first_row += kLanes) {  // the same on every lane
    const int r = first_row + lane;
    int begin = 0, end = 0;
    if (listed && r < rows) near_row_range(g, place, r, begin, end);
    unsigned long long hit = 0, near_hit = 0;
    int hits = 0, near_hits = 0;
    for (int j = begin; j < end; ++j) {
      const int in = append.lists_of(i, self, j, pos4[j]);
      const unsigned long long bit = j - begin < 64 ? 1ull << (j - begin) : 0;
      if (in & Append::kInList) ++hits, hit |= bit;
      if (kNear && (in & Append::kInNearList)) ++near_hits, near_hit |= bit;
    }
    int row_hits = 0, near_row_hits = 0;
    int slot = found + group_exclusive_sum<kLanes>(hits, lane, row_hits);
    int near_slot = near_found;
    if constexpr (kNear) near_slot += group_exclusive_sum<kLanes>(near_hits, lane, near_row_hits);
    for (; hit != 0; hit &= hit - 1) append.put_at(i, slot++, begin + __ffsll(hit) - 1);
    for (; near_hit != 0; near_hit &= near_hit - 1)
      append.put_near_at(i, near_slot++, begin + __ffsll(near_hit) - 1);
    for (int j = begin + 64; j < end; ++j) {  // past the bits
      const int in = append.lists_of(i, self, j, pos4[j]);
      if (in & Append::kInList) append.put_at(i, slot++, j);
      if (kNear && (in & Append::kInNearList)) append.put_near_at(i, near_slot++, j);
    }
    found += row_hits;
    near_found += near_row_hits;
  }
  if (exists && lane == 0) count[i] = min(found, append.capacity);
  record_most(found, stats);
  if constexpr (kNear) {
    if (exists && lane == 0) near_count[i] = min(near_found, append.near_capacity);
    record_most(near_found, stats + 2);
  }
}

// The thread builder with each block's lists staged in shared memory (entry k of thread
// t at staged[k blockDim + t], the short list's after the list's) and written out
// afterwards: the walk's hits come at different k on different threads, so storing them in
// place scatters one short store per entry; written out by k, a warp's stores are
// contiguous runs (ListAppend::flush). Needs blockDim x (capacity + the short list's)
// entries of shared memory (kStagingLimit); built in place otherwise. At 225k particles it
// took 0.326 ms against the threads builder's 0.356 ms storing entry by entry, but 0.324
// against 0.271 ms once that stored by chunks of four (H100, H200; profiling/RESULTS.md,
// seventeenth session): the staging's 40 KiB a block cost it occupancy.
template <class Entry, bool kNear>
__global__ void build_list_by_threads_staged_kernel(const Vec4* pos4, DeviceBuckets g,
                                                    ListAppend<Entry> append, int* count,
                                                    int* near_count, int* stats) {
  using Append = ListAppend<Entry>;
  extern __shared__ __align__(16) unsigned char staging_bytes[];
  const int stride = int(blockDim.x);
  Entry* staged = reinterpret_cast<Entry*>(staging_bytes) + threadIdx.x;
  Entry* near_staged = staged + std::size_t(append.capacity) * blockDim.x;
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  int near_found = 0;
  const int found = walk_particle(
      pos4, g, append, i, count, [&](const Vec4& self, int j, const Vec4& o, int& hits) {
        const int in = append.lists_of(i, self, j, o);
        if (in & Append::kInList) append.stage(staged, stride, append.capacity, i, j, hits);
        if (kNear && (in & Append::kInNearList))
          append.stage(near_staged, stride, append.near_capacity, i, j, near_found);
      });
  append.flush(append.entries, staged, stride, append.capacity, i, min(found, append.capacity));
  record_most(found, stats);
  if constexpr (kNear) {
    const int near_kept = min(near_found, append.near_capacity);
    if (i < g.num_particles) near_count[i] = near_kept;
    append.flush(append.near_entries, near_staged, stride, append.near_capacity, i, near_kept);
    record_most(near_found, stats + 2);
  }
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
        count[i] = min(found, append.capacity);
        most = max(most, found);
      });
  record_most(most, stats);
}

template <class Entry, bool kNear>
void launch_rows_builder(const Vec4* pos4, const DeviceBuckets& g, ListAppend<Entry> append,
                         int* count, int* near_count, int* stats, cudaStream_t stream) {
  const int blocks = int((std::size_t(g.num_particles) * kRowLanes + kBlock - 1) / kBlock);
  build_list_by_rows_kernel<Entry, kNear, kRowLanes>
      <<<blocks, kBlock, 0, stream>>>(pos4, g, append, count, near_count, stats);
}

template <class Entry>
void launch_builder(ListBuilder builder, const Vec4* pos4, const DeviceBuckets& g,
                    ListAppend<Entry> append, int* count, int* near_count, int* stats,
                    cudaStream_t stream) {
  const int n = g.num_particles;
  const bool near = append.near_entries != nullptr;
  const bool rows = builder == ListBuilder::kRows;
  if (near && !writes_short_list(builder))
    throw std::logic_error("neighbour list: a short list needs the threads or rows builder");
  const int blocks = (n + kBlock - 1) / kBlock;
  const std::size_t staging =
      std::size_t(kBlock) * (append.capacity + (near ? append.near_capacity : 0)) * sizeof(Entry);
  if (rows && near) {
    launch_rows_builder<Entry, true>(pos4, g, append, count, near_count, stats, stream);
  } else if (rows) {
    launch_rows_builder<Entry, false>(pos4, g, append, count, nullptr, stats, stream);
  } else if (builder == ListBuilder::kTiles) {
    MPS_CUDA_CHECK(cudaMemsetAsync(count, 0, std::size_t(n) * sizeof(int), stream));
    build_list_by_tiles_kernel<<<g.tiles.max_count, kBlock, tile_staging_bytes<Vec4>(), stream>>>(
        pos4, g, append, count, stats);
  } else {
    // A thread a particle, its lists staged where they fit the default 48 KiB of shared
    // memory, stored in place otherwise.
    using Kernel = void (*)(const Vec4*, DeviceBuckets, ListAppend<Entry>, int*, int*, int*);
    const bool staged = builder == ListBuilder::kStagedThreads && staging <= kStagingLimit;
    const Kernel kernel = staged ? (near ? build_list_by_threads_staged_kernel<Entry, true>
                                         : build_list_by_threads_staged_kernel<Entry, false>)
                                 : (near ? build_list_by_threads_kernel<Entry, true>
                                         : build_list_by_threads_kernel<Entry, false>);
    kernel<<<blocks, kBlock, staged ? staging : 0, stream>>>(pos4, g, append, count,
                                                             near ? near_count : nullptr, stats);
  }
  MPS_CUDA_LAUNCHED("neighbour list");
}

}  // namespace

NeighbourList::NeighbourList() {
  MPS_CUDA_CHECK(cudaMallocHost(&h_stats_, kStats * sizeof(int)));
  stats_.resize(kStats);
  int device = 0, sms = 0, threads_per_sm = 0;
  MPS_CUDA_CHECK(cudaGetDevice(&device));
  MPS_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
  MPS_CUDA_CHECK(
      cudaDeviceGetAttribute(&threads_per_sm, cudaDevAttrMaxThreadsPerMultiProcessor, device));
  // On an H100 the two builders' times cross near 108k particles, 0.4 of its resident
  // threads: interpolated between 19k (rows 42 us, threads 88 us) and 225k (313 against
  // 254 us; profiling/RESULTS.md, fifteenth session).
  few_particles_ = int(0.4 * double(sms) * double(threads_per_sm));
}

ListBuilder NeighbourList::builder_for(ListBuilder builder, int n) const {
  if (builder != ListBuilder::kRowsWhenFew) return builder;
  return n < few_particles_ ? ListBuilder::kRows : ListBuilder::kThreads;
}

NeighbourList::~NeighbourList() {
  cudaFreeHost(h_stats_);
}

void NeighbourList::Entries::resize(int n, bool compact) {
  count.resize(std::size_t(n));
  const std::size_t size = std::size_t(capacity) * std::size_t(n);
  // Only the form in use holds memory.
  index.resize(compact ? 0 : size);
  offset.resize(compact ? size : 0);
}

DeviceList NeighbourList::Entries::view(bool compact, int pitch, int lanes) const {
  return {count.get(), compact ? nullptr : index.get(), compact ? offset.get() : nullptr, pitch,
          lanes};
}

DeviceList NeighbourList::view() const {
  DeviceList v = list_.view(compact_, pitch_, lanes_);
  if (fluid_.count.size() != 0) {
    v.fluid = fluid_.number.get();
    v.fluid_count = fluid_.count.get();
  }
  return v;
}

namespace {
// The type rides in pos4's w, which the list build reads anyway.
struct IsFluidParticle {
  const Vec4* pos4;
  __device__ bool operator()(int i) const { return is_fluid(static_cast<std::int8_t>(pos4[i].w)); }
};
}  // namespace

void NeighbourList::FluidIndex::resize(int n) {
  number.resize(std::size_t(n));
  count.resize(n > 0 ? 1 : 0);
  std::size_t bytes = 0;
  if (n > 0)
    MPS_CUDA_CHECK(cub::DeviceSelect::If(nullptr, bytes, thrust::counting_iterator<int>(0),
                                         number.get(), count.get(), n, IsFluidParticle{nullptr}));
  scratch.resize(bytes);
}

void NeighbourList::FluidIndex::launch(const ParticleView& p, cudaStream_t stream) {
  if (count.size() == 0) return;
  std::size_t bytes = scratch.size();
  MPS_CUDA_CHECK(cub::DeviceSelect::If(scratch.get(), bytes, thrust::counting_iterator<int>(0),
                                       number.get(), count.get(), p.n, IsFluidParticle{p.pos4},
                                       stream));
}

DeviceList NeighbourList::near_view() const {
  return near_radius_ > 0 ? near_.view(compact_, pitch_, lanes_) : DeviceList{};
}

void NeighbourList::prepare(int n, bool compact) {
  pitch_ = n;
  lanes_ = asked_lanes_;
  if (compact != asked_compact_) compact_ = compact;  // a new request: try the compact form
  asked_compact_ = compact;
  list_.resize(n, compact_);
  near_.resize(near_radius_ > 0 ? n : 0, compact_);
  // Too few particles to fill the GPU: the passes wait on latency, and the index's load
  // at each thread's start costs more than the idle lanes (the textbook case's median step
  // 5 % longer with it, profiling/RESULTS.md).
  fluid_.resize(asked_fluid_index_ && n >= few_particles_ ? n : 0);
}

template <class Entry>
void NeighbourList::launch_as(const ParticleView& p, const DeviceBuckets& g, real radius,
                              ListBuilder builder, cudaStream_t stream) {
  const bool near = near_radius_ > 0;
  const ListAppend<Entry> append{list_.at<Entry>(),
                                 g.num_particles,
                                 lanes_,
                                 list_.capacity,
                                 radius * radius,
                                 stats_.get() + 1,
                                 dummies_,
                                 near ? near_.at<Entry>() : nullptr,
                                 near_.capacity,
                                 near_radius_ * near_radius_};
  // The slices' window reaches a side (and a margin): a longer radius walks whole rows.
  DeviceBuckets rows = g;
  if (radius * g.inv_side > real(1.0001)) rows.slice_first = nullptr;
  launch_builder(builder_for(builder, g.num_particles), p.pos4, rows, append, list_.count.get(),
                 near ? near_.count.get() : nullptr, stats_.get(), stream);
}

void NeighbourList::launch(const ParticleView& p, const DeviceBuckets& g, real radius,
                           ListBuilder builder, cudaStream_t stream) {
  const int n = g.num_particles;
  if (n == 0) return;
  MPS_CUDA_CHECK(cudaMemsetAsync(stats_.get(), 0, kStats * sizeof(int), stream));
  if (compact_)
    launch_as<short>(p, g, radius, builder, stream);
  else
    launch_as<int>(p, g, radius, builder, stream);
  fluid_.launch(p, stream);
}

ListFit NeighbourList::fit() const {
  return {stats_.get(), list_.capacity, near_capacity(), compact_};
}

bool NeighbourList::complete(int n, cudaStream_t stream) {
  if (n == 0) return true;
  stats_.download(h_stats_, kStats, stream);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
  if (ListFit::fits(h_stats_, list_.capacity, near_capacity(), compact_)) return true;
  const bool too_far = compact_ && h_stats_[1] != 0;
  const bool short_of = h_stats_[0] > list_.capacity;
  const bool near_short_of = near_radius_ > 0 && h_stats_[2] > near_.capacity;
  if (too_far) compact_ = false;  // this set's neighbours lie too far apart in memory
  const auto grown = [](int most) { return (most * 5 / 4 + 31) / 32 * 32; };  // headroom
  if (short_of) list_.capacity = grown(h_stats_[0]);
  if (near_short_of) near_.capacity = grown(h_stats_[2]);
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

// Neighbour-loop engines for the GPU, generic over a pair term (mps/pair_terms.hpp):
//   opt1  the paper's optimisation 1: one thread per bucket;
//   opt2  the paper's optimisation 2: one block per bucket, one thread per particle, the
//         27 neighbour buckets' data staged in shared memory (the paper's 16,200-byte
//         budget), in chunks when a bucket outgrows the block or the buffer;
//   thread  one thread per particle over the 9 contiguous row ranges of its 3x3x3
//         buckets: the straightforward baseline (performance.md's 107 us pass);
//   warp  one warp per bucket, each particle's candidates split over a group of lanes
//         (fills the lanes opt2 leaves idle with ~10 particles per bucket), partial sums
//         combined by warp shuffles;
//   list  one thread per particle over its Verlet list (neighbour_list.hpp);
//   tile  one block per run of kTileBuckets buckets along x, their 9 neighbour rows
//         staged in shared memory with coalesced loads (bucket_tiles.cuh), each particle
//         sweeping its 27 buckets there; keeps the sort between rebuilds like the list.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "bucket_rows.cuh"
#include "bucket_tiles.cuh"
#include "cuda_check.hpp"
#include "device_buckets.cuh"
#include "physics/continuity_density.hpp"
#include "physics/pair_terms.hpp"
#include "solver/engine_table.hpp"

namespace mps::cuda {

// Bytes of neighbour data opt2 may stage: the paper's 16,200 bytes less the 27 bucket
// structs (1,944 bytes).
constexpr int kStagingBytes = 14256;

// ---- opt1 ------------------------------------------------------------------------------
template <class Term>
__global__ void opt1_kernel(Term term, DeviceBuckets g) {
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= g.num_buckets) return;
  const int first = g.first[b], count = g.count[b];
  for (int i = first; i < first + count; ++i) {
    if (!term.applies(i)) continue;
    const auto self = term.self(i);
    typename Term::Acc acc{};
    for (int k = 0; k < g.stencil; ++k) {
      const int nb = neighbour_bucket(g, b, k);
      if (nb < 0) continue;
      const int jf = g.first[nb], jn = g.count[nb];
      for (int j = jf; j < jf + jn; ++j) term.add(acc, self, term.other(j));
    }
    term.finish(i, self, acc);
  }
}

// ---- opt2 ------------------------------------------------------------------------------
template <class Term>
__global__ void opt2_kernel(Term term, DeviceBuckets g) {
  using Other = typename Term::Other;
  constexpr int kCapacity = kStagingBytes / int(sizeof(Other));
  // Raw storage: Other has default member initialisers, which __shared__ forbids.
  __shared__ alignas(16) unsigned char raw[kCapacity * sizeof(Other)];
  __shared__ int range_first[27], range_start[28];
  Other* staged = reinterpret_cast<Other*>(raw);

  const int b = blockIdx.x;
  const int first = g.first[b], count = g.count[b];
  if (count == 0) return;  // uniform over the block
  if (threadIdx.x == 0) {
    int total = 0;
    for (int k = 0; k < 27; ++k) {
      const int nb = k < g.stencil ? neighbour_bucket(g, b, k) : -1;
      range_first[k] = nb < 0 ? 0 : g.first[nb];
      range_start[k] = total;
      total += nb < 0 ? 0 : g.count[nb];
    }
    range_start[27] = total;
  }
  __syncthreads();
  const int total = range_start[27];

  for (int i0 = 0; i0 < count; i0 += blockDim.x) {
    const int i = first + i0 + int(threadIdx.x);
    const bool mine = i0 + int(threadIdx.x) < count && term.applies(i);
    typename Term::Self self{};
    if (mine) self = term.self(i);
    typename Term::Acc acc{};
    for (int c0 = 0; c0 < total; c0 += kCapacity) {
      const int len = min(kCapacity, total - c0);
      for (int m = threadIdx.x; m < len; m += blockDim.x) {
        const int q = c0 + m;
        int k = 0;
        while (range_start[k + 1] <= q) ++k;
        staged[m] = term.other(range_first[k] + q - range_start[k]);
      }
      __syncthreads();
      if (mine)
        for (int m = 0; m < len; ++m) term.add(acc, self, staged[m]);
      __syncthreads();
    }
    if (mine) term.finish(i, self, acc);
  }
}

// ---- warp ------------------------------------------------------------------------------
__device__ __forceinline__ void shuffle_combine(real& a, int lane_mask) {
  combine(a, __shfl_xor_sync(0xffffffffu, a, lane_mask));
}
__device__ __forceinline__ Vec3 shuffled(Vec3 a, int lane_mask) {
  return {__shfl_xor_sync(0xffffffffu, a.x, lane_mask),
          __shfl_xor_sync(0xffffffffu, a.y, lane_mask),
          __shfl_xor_sync(0xffffffffu, a.z, lane_mask)};
}
__device__ __forceinline__ void shuffle_combine(Vec3& a, int lane_mask) {
  combine(a, shuffled(a, lane_mask));
}
__device__ __forceinline__ void shuffle_combine(MinAcc& a, int lane_mask) {
  combine(a, MinAcc{__shfl_xor_sync(0xffffffffu, a.value, lane_mask)});
}
__device__ __forceinline__ void shuffle_combine(WeightedMeanAcc& a, int lane_mask) {
  combine(a, WeightedMeanAcc{__shfl_xor_sync(0xffffffffu, a.weight, lane_mask),
                             __shfl_xor_sync(0xffffffffu, a.weighted, lane_mask)});
}
// Accumulators of several vectors combine vector by vector.
__device__ __forceinline__ void shuffle_combine(ShiftAcc& a, int lane_mask) {
  shuffle_combine(a.gradient, lane_mask);
  shuffle_combine(a.normal, lane_mask);
}
__device__ __forceinline__ void shuffle_combine(SymMat3& a, int lane_mask) {
  shuffle_combine(a.diagonal, lane_mask);
  shuffle_combine(a.off_diagonal, lane_mask);
}
__device__ __forceinline__ void shuffle_combine(RunningMinimumAcc& a, int lane_mask) {
  combine(a, RunningMinimumAcc{shuffled(a.sum, lane_mask), shuffled(a.moment, lane_mask),
                               __shfl_xor_sync(0xffffffffu, a.least, lane_mask)});
}
__device__ __forceinline__ void shuffle_combine(CorrectedGradientAcc& a, int lane_mask) {
  shuffle_combine(a.gradient, lane_mask);
  shuffle_combine(a.moment, lane_mask);
}
__device__ __forceinline__ void shuffle_combine(DensityCollisionAcc& a, int lane_mask) {
  shuffle_combine(a.density, lane_mask);
  shuffle_combine(a.collision, lane_mask);
}
__device__ __forceinline__ void shuffle_combine(ContinuityAcc& a, int lane_mask) {
  shuffle_combine(a.density, lane_mask);
  shuffle_combine(a.divergence, lane_mask);
  shuffle_combine(a.diffusion, lane_mask);
}

// ---- a thread per particle: the least pressure first ------------------------------------
// The minimum form reads each particle's least neighbour pressure (MinPressureTerm). An
// engine that gives a particle one thread (thread, list) can walk its neighbours twice,
// the least pressure first, instead of in a pass of its own: a launch and a pass over
// every neighbour fewer per step (engine list-fusedmin, finds_least_pressure_in_gradient).
template <class Term>
struct LeastPressureFirst : Term {
  MPS_HD MinPressureTerm prepass() const { return {this->p, this->k}; }
};
// Whether a term applies to the fluid alone (kFluidOnly), so that a list pass may walk the
// fluid's numbers (DeviceList::fluid) instead of every particle.
template <class T, class = void>
struct fluid_only : std::false_type {};
template <class T>
struct fluid_only<T, std::void_t<decltype(T::kFluidOnly)>> : std::bool_constant<T::kFluidOnly> {};

template <class T, class = void>
struct has_prepass : std::false_type {};
template <class T>
struct has_prepass<T, std::void_t<decltype(std::declval<const T&>().prepass())>> : std::true_type {
};

// One particle's pass, visit(term, acc, self) adding its neighbours: the prepass first
// where the term has one (its finish stores what term.self reads).
template <class Term, class Visit>
__device__ __forceinline__ void particle_pass(const Term& term, int i, const Visit& visit) {
  if constexpr (has_prepass<Term>::value) particle_pass(term.prepass(), i, visit);
  const auto self = term.self(i);
  typename Term::Acc acc{};
  visit(term, acc, self);
  term.finish(i, self, acc);
}

// ---- thread ----------------------------------------------------------------------------
template <class Term>
__global__ void thread_kernel(Term term, DeviceBuckets g) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= g.num_particles) return;
  const int b = g.bucket_of_particle(i);
  // The sentinel bucket: inactive.
  if (b >= g.num_buckets || !g.subset.includes(i) || !term.applies(i)) return;
  particle_pass(term, i, [&](const auto& t, auto& acc, const auto& self) {
    for_each_candidate(g, b, [&](int j) { t.add(acc, self, t.other(j)); });
  });
}

// ---- list ------------------------------------------------------------------------------
// The pass waits on two dependent loads per entry (the list, then the neighbour), so
// entries are loaded Batch at a time to keep more of them in flight; the sum still
// runs in list order. The last, part-filled batch is loaded at once too (entries past n
// neither loaded nor added), not walked one by one: a lane's walk takes ceil(entries /
// Batch) round trips.
// Walks entries k, k + step, ... below n of particle i's list, the first at next, one step
// apart by stride (both list kernels).
// kCount entries from k, their loads in flight together, added in order; kMasked: only
// those below n (the last, part-filled batch).
template <int kCount, bool kMasked, class Term, class Entry>
__device__ __forceinline__ void walk_batch(const Term& t, typename Term::Acc& acc,
                                           const typename Term::Self& self, int i,
                                           const Entry* next, int k, int n, int step,
                                           std::size_t stride) {
  const auto in = [&](int b) { return !kMasked || k + b * step < n; };
  Entry e[kCount];
#pragma unroll
  for (int b = 0; b < kCount; ++b)
    if (in(b)) e[b] = next[b * stride];
  typename Term::Other o[kCount];
#pragma unroll
  for (int b = 0; b < kCount; ++b)
    if (in(b)) o[b] = t.other(list_neighbour(i, e[b]));
#pragma unroll
  for (int b = 0; b < kCount; ++b)
    if (in(b)) t.add(acc, self, o[b]);
}

template <int kBatch, class Term, class Entry>
__device__ __forceinline__ void walk_list(const Term& t, typename Term::Acc& acc,
                                          const typename Term::Self& self, int i, const Entry* next,
                                          int k, int n, int step, std::size_t stride) {
  for (; k + (kBatch - 1) * step < n; k += kBatch * step, next += kBatch * stride)
    walk_batch<kBatch, false>(t, acc, self, i, next, k, n, step, stride);
  if constexpr (kBatch > 1)
    if (k < n) walk_batch<kBatch - 1, true>(t, acc, self, i, next, k, n, step, stride);
}

// One lane a particle: the list's interleave is 1 (the engine's lanes).
template <int kBatch, class Entry, class Term>
__global__ void list_kernel(Term term, DeviceBuckets g, const Entry* entries) {
  const int i = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= g.num_particles || !g.subset.includes(i) || !term.applies(i)) return;
  const int n = g.list.count[i];
  particle_pass(term, i, [&](const auto& t, auto& acc, const auto& self) {
    walk_list<kBatch>(t, acc, self, i, entries + i, 0, n, 1, std::size_t(g.list.pitch));
  });
}

// kLanes lanes per particle: lane l of a particle's group walks its entries l, l + kLanes,
// ..., and the group combines its sums by warp shuffles. The same list then has kLanes
// times the loads in flight, and a pass over the fluid alone fills more of the GPU's
// threads. Every lane reaches the shuffles (no early return). Lane 0 finishes. The list's
// interleave is 1 or kLanes (list_slot): either way a lane's next entry lies kLanes pitch
// further.
template <int kBatch, int kLanes, class Entry, class Term>
__device__ __forceinline__ void lanes_pass(const Term& term, const DeviceBuckets& g,
                                           const Entry* entries, int i, int lane, bool mine) {
  const int n = mine ? g.list.count[i] : 0;
  typename Term::Self self{};
  if (mine) self = term.self(i);
  typename Term::Acc acc{};
  const Entry* next = entries + (mine ? list_slot(g.list.pitch, g.list.lanes, i, lane) : 0);
  walk_list<kBatch>(term, acc, self, i, next, lane, n, kLanes,
                    std::size_t(kLanes) * std::size_t(g.list.pitch));
  for (int m = 1; m < kLanes; m <<= 1) shuffle_combine(acc, m);
  if (mine && lane == 0) term.finish(i, self, acc);
}

// A term with a prepass (the least pressure first) walks the list twice; the group
// waits for lane 0's store of the first result, which the second walk's self reads.
template <int kBatch, int kLanes, class Entry, class Term>
__global__ void list_lanes_kernel(Term term, DeviceBuckets g, const Entry* entries) {
  static_assert(kLanes > 1 && 32 % kLanes == 0, "a particle's lanes lie within one warp");
  const int t = int(blockIdx.x * blockDim.x + threadIdx.x);
  const int lane = t % kLanes;
  int i = t / kLanes;
  if constexpr (fluid_only<Term>::value)
    if (g.list.fluid != nullptr) i = i < *g.list.fluid_count ? g.list.fluid[i] : g.num_particles;
  const bool mine = i < g.num_particles && g.subset.includes(i) && term.applies(i);
  if constexpr (has_prepass<Term>::value) {
    lanes_pass<kBatch, kLanes>(term.prepass(), g, entries, i, lane, mine);
    __syncwarp();
  }
  lanes_pass<kBatch, kLanes>(term, g, entries, i, lane, mine);
}

template <int kBatch, int kLanes, class Term>
void launch_list(const Term& term, const DeviceBuckets& g, int block, cudaStream_t stream) {
  const int grid = int((std::int64_t(g.num_particles) * kLanes + block - 1) / block);
  if constexpr (kLanes == 1) {
    if (g.list.offset != nullptr)
      list_kernel<kBatch><<<grid, block, 0, stream>>>(term, g, g.list.offset);
    else
      list_kernel<kBatch><<<grid, block, 0, stream>>>(term, g, g.list.index);
  } else {
    if (g.list.offset != nullptr)
      list_lanes_kernel<kBatch, kLanes><<<grid, block, 0, stream>>>(term, g, g.list.offset);
    else
      list_lanes_kernel<kBatch, kLanes><<<grid, block, 0, stream>>>(term, g, g.list.index);
  }
}

// Lanes per particle: the largest power of two with lanes * count <= 32.
__device__ __forceinline__ int lanes_per_particle(int count) {
  int lanes = 32;
  while (lanes > 1 && lanes * count > 32) lanes >>= 1;
  return lanes;
}

template <class Term>
__global__ void warp_kernel(Term term, DeviceBuckets g) {
  const int warp = int((blockIdx.x * blockDim.x + threadIdx.x) >> 5);
  const int lane = int(threadIdx.x & 31);
  if (warp >= g.num_buckets) return;  // whole warp
  const int first = g.first[warp], count = g.count[warp];
  if (count == 0) return;

  int row_begin[9], row_end[9];
  row_ranges(g, warp, row_begin, row_end);

  const int lanes = lanes_per_particle(count);
  const int per_pass = 32 / lanes;
  const int slot = lane / lanes, part = lane % lanes;
  for (int i0 = 0; i0 < count; i0 += per_pass) {
    const int i = first + i0 + slot;
    const bool mine = i0 + slot < count && term.applies(i);
    typename Term::Acc acc{};
    typename Term::Self self{};
    if (mine) {
      self = term.self(i);
#pragma unroll
      for (int r = 0; r < 9; ++r)
        for (int j = row_begin[r] + part; j < row_end[r]; j += lanes)
          term.add(acc, self, term.other(j));
    }
    for (int m = 1; m < lanes; m <<= 1) shuffle_combine(acc, m);
    if (mine && part == 0) term.finish(i, self, acc);
  }
}

// ---- tile -----------------------------------------------------------------------------
template <class Term>
__global__ void tile_kernel(Term term, DeviceBuckets g) {
  using Other = typename Term::Other;
  extern __shared__ __align__(16) unsigned char tile_raw[];
  __shared__ TileLayout t;
  plan_tile(g, t);
  if (t.own_end == t.own_begin) return;  // uniform over the block
  typename Term::Self self{};
  typename Term::Acc acc{};
  sweep_tile(
      t, g, reinterpret_cast<Other*>(tile_raw), [&](int j) { return term.other(j); },
      [&](int i) {
        if (!term.applies(i)) return false;
        self = term.self(i);
        acc = typename Term::Acc{};
        return true;
      },
      [&](int, const Other& o) { term.add(acc, self, o); },
      [&](int i) { term.finish(i, self, acc); });
}

// ---- launch ----------------------------------------------------------------------------
// Which engines' kernels a launch instantiates. CUDA loads a translation unit's kernels
// (its module, decompressed from the fat binary) whole, at the first launch of any of
// them. A stage with many terms therefore keeps the kernels of the four-lane list engine,
// which the default engines run, in a module apart from the other engines' (the stage's
// file and other_engines.cu): a run of the default loads the small one alone.
enum class EngineSet { kAll, kLanes4List, kOthers };
inline bool in_engine_set(EngineSet set, const EngineConfig& cfg) {
  return set == EngineSet::kAll ||
         (set == EngineSet::kLanes4List) == in_stage_modules(cfg.engine, cfg.list_lanes);
}
// Calls f with std::integral_constant<EngineSet, S>: the set whose module holds cfg's
// kernels.
template <class F>
void with_engine_set(const EngineConfig& cfg, F&& f) {
  if (in_engine_set(EngineSet::kLanes4List, cfg))
    return f(std::integral_constant<EngineSet, EngineSet::kLanes4List>{});
  f(std::integral_constant<EngineSet, EngineSet::kOthers>{});
}
inline void check_engine_set(EngineSet set, const EngineConfig& cfg, const char* stage) {
  if (!in_engine_set(set, cfg))
    throw std::logic_error(std::string(stage) + ": the engine's kernels are in another module");
}

// The engines that walk the buckets (all but the list).
template <class Term>
void launch_bucket_engine(const Term& term, const DeviceBuckets& g, const EngineConfig& cfg,
                          cudaStream_t stream, const char* stage) {
  const int block = cfg.block_size;
  // A term with a prepass runs only on the engines with a thread per particle.
  constexpr bool kAnyEngine = !has_prepass<Term>::value;
  if (!kAnyEngine && cfg.engine != Engine::kThread)
    throw std::logic_error(std::string(stage) + ": a prepass needs a particle's own threads");
  switch (cfg.engine) {
    case Engine::kOpt1:
      if constexpr (kAnyEngine)
        opt1_kernel<<<(g.num_buckets + block - 1) / block, block, 0, stream>>>(term, g);
      break;
    case Engine::kOpt2:
      if constexpr (kAnyEngine) opt2_kernel<<<g.num_buckets, block, 0, stream>>>(term, g);
      break;
    case Engine::kThread:
      if (g.num_particles > 0)
        thread_kernel<<<(g.num_particles + block - 1) / block, block, 0, stream>>>(term, g);
      break;
    case Engine::kList:
      throw std::logic_error(std::string(stage) +
                             ": the list engine's launch is launch_list_engine");
    case Engine::kWarp:
      if constexpr (kAnyEngine) {
        const int warps_per_block = block / 32;
        warp_kernel<<<(g.num_buckets + warps_per_block - 1) / warps_per_block, block, 0, stream>>>(
            term, g);
      }
      break;
    case Engine::kTile:
      if constexpr (kAnyEngine)
        tile_kernel<<<g.tiles.max_count, block, tile_staging_bytes<typename Term::Other>(),
                      stream>>>(term, g);
      break;
    case Engine::kSimd:
      throw std::logic_error(std::string(stage) + ": simd is a CPU engine");
  }
  MPS_CUDA_LAUNCHED(stage);
}

// The list engine's kernels alone: for the terms only its fused stages use, which need no
// kernels of the other engines.
template <EngineSet kSet = EngineSet::kAll, class Term>
void launch_list_engine(const Term& term, const DeviceBuckets& g, const EngineConfig& cfg,
                        cudaStream_t stream, const char* stage) {
  if (cfg.engine != Engine::kList)
    throw std::logic_error(std::string(stage) + ": a list engine's stage");
  check_engine_set(kSet, cfg, stage);
  if (g.list.count == nullptr) throw std::logic_error(std::string(stage) + ": no neighbour list");
  if (g.num_buckets == 0 || g.num_particles == 0) return;
  const int block = cfg.block_size;
  if (cfg.list_lanes == 4) {
    if constexpr (kSet != EngineSet::kOthers) launch_list<4, 4>(term, g, block, stream);
  } else if constexpr (kSet != EngineSet::kLanes4List) {
    if (cfg.list_lanes == 2) {  // the batch of 4
      launch_list<4, 2>(term, g, block, stream);
    } else if (cfg.list_batch == 1) {
      launch_list<1, 1>(term, g, block, stream);
    } else if (cfg.list_batch == 8) {
      launch_list<8, 1>(term, g, block, stream);
    } else {
      launch_list<4, 1>(term, g, block, stream);
    }
  }
  MPS_CUDA_LAUNCHED(stage);
}

template <EngineSet kSet = EngineSet::kAll, class Term>
void launch_engine(const Term& term, const DeviceBuckets& g, const EngineConfig& cfg,
                   cudaStream_t stream, const char* stage) {
  if (g.num_buckets == 0) return;
  if (cfg.engine == Engine::kList) return launch_list_engine<kSet>(term, g, cfg, stream, stage);
  check_engine_set(kSet, cfg, stage);
  if constexpr (kSet != EngineSet::kLanes4List) launch_bucket_engine(term, g, cfg, stream, stage);
}

}  // namespace mps::cuda

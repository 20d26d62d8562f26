// The neighbour engines of every backend, in one table: the CLI, its usage text, the
// backends and the benchmark all read it. The paper's names: opt1 (1 thread / 1 bucket)
// and opt2 (1 block / 1 bucket with shared-memory staging); docs/architecture.md maps
// each to its files.
#pragma once

#include <string>

#include "mps/solver.hpp"

namespace mps {

enum class Engine {
  kOpt1,    // CPU and GPU: the paper's opt 1, a bucket's particles by one thread
  kOpt2,    // GPU: the paper's opt 2, a block per bucket, 27 buckets staged in shared memory
  kWarp,    // GPU: a warp per bucket, each particle's candidates over a group of lanes
  kThread,  // GPU: a thread per particle over the 9 contiguous rows of its 27 buckets
  kList,    // GPU: a thread per particle over its Verlet list (rebuilt only when needed)
  kTile,    // GPU: a block per run of buckets along x, their 9 neighbour rows staged
  kSimd,    // CPU: candidate rows staged per bucket, vectorised with omp simd (density,
            // viscosity, collision, minimum pressure, gradient)
};

// How the list engine builds its lists after a sort (cuda/neighbour_list.cu): a thread
// per particle over its 9 bucket rows, the same with each block's lists staged in shared
// memory and written out in contiguous runs, a block per bucket tile staged in shared
// memory, 8 lanes per particle each walking its own rows, or the threads builder where
// the particles fill the GPU and the rows builder where they are too few to (below
// 0.4 of its resident threads: 108k particles on an H100; profiling/RESULTS.md, fifteenth
// session). All list the same neighbours in the same order.
enum class ListBuilder { kThreads, kStagedThreads, kTiles, kRows, kRowsWhenFew };
inline constexpr int kListBuilders = 5;
// "threads", "staged threads", ... (benchmarks and tests).
inline const char* list_builder_name(ListBuilder b) {
  constexpr const char* names[kListBuilders] = {"threads", "staged threads", "tiles", "rows x8",
                                                "threads or rows x8 (by size)"};
  return names[int(b)];
}
// Whether the builder also writes the collision's short list (the tile builder's walk
// writes none).
inline bool writes_short_list(ListBuilder b) {
  return b != ListBuilder::kTiles;
}
// The builder every list engine uses unless its entry names another.
inline constexpr ListBuilder kDefaultListBuilder = ListBuilder::kThreads;

struct EngineEntry {
  const char* name;
  Backend backend;
  Engine engine;
  int default_block;  // GPU threads per block (0 on the CPU)
  int list_batch;     // list engine: entries loaded before use
  bool list_compact;  // list engine: 16-bit offsets where every offset fits
  bool is_default;    // the backend's default: the fastest measured (profiling/RESULTS.md)
  // The bucket skin the engine runs best with where the case sets none (0: the case's
  // default). The list engine keeps its lists until a pair could have closed the skin:
  // over the full 1 s dam break on an H100, 0.3 took 5.64 s against 7.32 s at 0.1
  // (3,742 rebuilds against 14,321; sweep 0.1-0.6 in profiling/RESULTS.md). With four
  // lanes a list, 0.2 took 5.07 s against 5.09 (0.25), 5.13-5.16 (0.3) and 5.57 (0.35).
  // With the collision's short list (the default), 0.3 took 5.03-5.05 s against
  // 5.25-5.35 (0.2), 4.99-5.05 (0.25) and 5.35 (0.35) (H100, fifteenth session).
  double bucket_skin;
  const char* summary;
  ListBuilder list_builder = kDefaultListBuilder;  // list engine: how its lists are built
  // List engine: the minimum form's least pressure found by a first walk of the gradient
  // pass instead of in a pass of its own.
  bool least_pressure_first = false;
  // List engine: lanes that share a particle's list (1, 2 or 4), each walking every
  // lanes-th entry, their sums combined by warp shuffles. list-lanes4-fusedmin has both:
  // over the full 1 s dam break on an H100 it took 5.14 s against list's 6.08 s
  // (profiling/RESULTS.md, thirteenth session).
  int list_lanes = 1;
  // CPU: sorts by bucket only when a pair could have closed the bucket skin since the last
  // sort (the list engine's rule), not every step. Its sums then depend on where the last
  // sort was, which a checkpoint keeps (Solver::last_sort_positions), so a restart still
  // matches an uninterrupted run to the last bit.
  bool sorts_when_due = false;
  // List engine: the collision walks a short list of its own, the pairs within the
  // collision distance plus the skin (0.9 + 0.42 l0 against the list's 2.52 l0 at skin
  // 0.2: a seventh of the entries), written by the same walk of the list build. The
  // default, list-lanes4-fusedmin-collision, has it: its median step of the full dam
  // break is 8.5 % shorter than list-lanes4-fusedmin's (H100, fourteenth session).
  bool collision_list = false;
  // List engine (with lanes): the lists' entries interleaved lane by lane (list_slot in
  // cuda/device_buckets.cuh), so that the lanes of consecutive particles read contiguous
  // runs. The default, list-lanes4-fusedmin-collision-interleaved, has it: the full dam
  // break's steps took 4.48-4.50 s against 4.75-4.76 s without (H100, seventeenth session).
  bool list_interleaved = false;
  // GPU: the collision computed by the density pass's walk (DensityAndCollisionTerm), its
  // velocities taken by the gradient pass: two launches fewer a step, and no short list.
  bool collision_in_density = false;
  // The bucket skin where the case sets none and has fewer than kSmallCaseParticles
  // particles (0: bucket_skin). Too few to fill the GPU, their passes cost little more
  // for longer lists, while a rebuild's dozen launches cost the same: the textbook case
  // (19k) took 0.0627 ms a step at 0.4 against 0.0740 at 0.3 (473 rebuilds against 787),
  // the dam break (225k) is fastest at 0.25-0.3 (H100, profiling/RESULTS.md).
  double small_case_skin = 0;
  // List engine with least_pressure_first: the least pressure found by the gradient pass's
  // one walk, the sum moved to each lower pressure as it is met (RunningMinimumGradientTerm
  // in src/physics/pair_terms.hpp), instead of by a first walk. The corrected gradient
  // (physics.gradient_correction = "matrix") still walks twice. The default,
  // list-lanes4-runningmin-densitycollision, has it: the full dam break's mean step 0.1568 ms
  // against 0.1683 ms for list-lanes4-fusedmin-densitycollision (H200, twenty-third session).
  bool least_pressure_running = false;
  // List engine: each build also lists the fluid particles' numbers in order, and the
  // passes over the fluid alone (viscosity, gradient) walk those, so that no lane of
  // theirs idles on a wall or a dummy particle (where the particles fill the GPU: fewer wait
  // on latency, and the index's load costs them more). The sums are the same, bit for bit. The
  // default, list-lanes4-runningmin-densitycollision-fluidindex, has it: the full dam
  // break's mean step 0.1566-0.1568 ms against 0.1579-0.1581 ms without (H200,
  // twenty-fourth session).
  bool fluid_index = false;
};

// Whether an engine's kernels of the viscosity, density and gradient stages sit in those
// stages' own modules, which CUDA loads whole at their first launch (the four-lane list
// engine's, the default's), or in cuda/other_engines.cu's (cuda::EngineSet).
inline bool in_stage_modules(Engine engine, int list_lanes) {
  return engine == Engine::kList && list_lanes == 4;
}

// Below this many particles an engine's small_case_skin applies: about the particles an
// H100's resident threads hold at the list builders' own switch (0.4 of them: 108k).
inline constexpr long kSmallCaseParticles = 100000;

inline constexpr EngineEntry kEngines[] = {
    {"list", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list, 4 entries loaded at a time, 16-bit offsets"},
    {"tile", Backend::kCuda, Engine::kTile, 128, 0, false, false, 0.2,
     "block per run of buckets along x, 9 neighbour rows staged in shared memory"},
    {"thread", Backend::kCuda, Engine::kThread, 128, 0, false, false, 0,
     "thread per particle over the 9 rows of its 27 buckets"},
    {"warp", Backend::kCuda, Engine::kWarp, 128, 0, false, false, 0,
     "warp per bucket, candidates split over lanes"},
    {"opt2", Backend::kCuda, Engine::kOpt2, 64, 0, false, false, 0,
     "paper opt 2: block per bucket, 27 buckets staged in shared memory"},
    {"opt1", Backend::kCuda, Engine::kOpt1, 64, 0, false, false, 0,
     "paper opt 1: thread per bucket"},
    {"list-batch1", Backend::kCuda, Engine::kList, 128, 1, true, false, 0.3,
     "Verlet list, one entry at a time"},
    {"list-batch8", Backend::kCuda, Engine::kList, 128, 8, true, false, 0.3,
     "Verlet list, 8 entries loaded at a time"},
    {"list-wide", Backend::kCuda, Engine::kList, 128, 4, false, false, 0.3,
     "Verlet list, 32-bit entries"},
    {"list-tilebuild", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list as list, built by a block per bucket tile", ListBuilder::kTiles},
    {"list-staged", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list as list, built with its entries staged in shared memory",
     ListBuilder::kStagedThreads},
    {"list-fusedmin", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list as list, the least pressure found by the gradient pass's first walk",
     kDefaultListBuilder, true},
    {"list-lanes2", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list as list, each particle's entries shared by 2 lanes", kDefaultListBuilder, false,
     2},
    {"list-lanes4", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "Verlet list as list, each particle's entries shared by 4 lanes", kDefaultListBuilder, false,
     4},
    {"list-lanes4-fusedmin", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.2,
     "list-lanes4, the least pressure found by the gradient pass's first walk", kDefaultListBuilder,
     true, 4},
    {"list-lanes4-fusedmin-collision", Backend::kCuda, Engine::kList, 128, 4, true, false, 0.3,
     "list-lanes4-fusedmin, the collision over a short list of its own", ListBuilder::kRowsWhenFew,
     true, 4, false, true},
    {"list-lanes4-fusedmin-collision-interleaved", Backend::kCuda, Engine::kList, 128, 4, true,
     false, 0.3, "list-lanes4-fusedmin-collision, the lists interleaved lane by lane",
     ListBuilder::kRowsWhenFew, true, 4, false, true, true},
    {"list-lanes4-fusedmin-densitycollision", Backend::kCuda, Engine::kList, 128, 4, true, false,
     0.3,
     "list-lanes4-fusedmin-collision-interleaved, the collision found by the density pass's walk "
     "instead of over a short list",
     ListBuilder::kRowsWhenFew, true, 4, false, false, true, true, 0.4},
    {"list-lanes4-runningmin-densitycollision", Backend::kCuda, Engine::kList, 128, 4, true, false,
     0.3,
     "list-lanes4-fusedmin-densitycollision, the least pressure found within the gradient's "
     "one walk",
     ListBuilder::kRowsWhenFew, true, 4, false, false, true, true, 0.4, true},
    {"list-lanes4-runningmin-densitycollision-fluidindex", Backend::kCuda, Engine::kList, 128, 4,
     true, true, 0.3,
     "list-lanes4-runningmin-densitycollision, the fluid's passes over an index of the fluid "
     "particles",
     ListBuilder::kRowsWhenFew, true, 4, false, false, true, true, 0.4, true, true},
    {"list-lanes4-fusedmin-collision-threadbuild", Backend::kCuda, Engine::kList, 128, 4, true,
     false, 0.3,
     "list-lanes4-fusedmin-collision-interleaved, its lists always built in place by a thread a "
     "particle",
     ListBuilder::kThreads, true, 4, false, true, true},
    {"simd", Backend::kCpu, Engine::kSimd, 0, 0, false, true, 0,
     "density, viscosity, collision, least pressure, gradient by vectorised rows (others as opt1)"},
    {"simd-kept", Backend::kCpu, Engine::kSimd, 0, 0, false, false, 0.2,
     "simd, sorting by bucket only when the bucket skin could have been closed",
     kDefaultListBuilder, false, 1, true},
    {"opt1", Backend::kCpu, Engine::kOpt1, 0, 0, false, false, 0,
     "paper opt 1: thread per bucket, every stage"},
};

// The backend's engine of that name ("" = its default); throws std::runtime_error
// naming the engines it has.
const EngineEntry& find_engine(Backend backend, const std::string& name);
// The physics a run of `particles` particles on that backend and engine uses: the case's,
// with the engine's bucket skin where the case sets none.
PhysicsParams physics_for(Backend backend, const SolverOptions& options, PhysicsParams physics,
                          long particles);
// "list (default), thread, warp, ..." for usage and error texts.
std::string engine_names(Backend backend);

}  // namespace mps

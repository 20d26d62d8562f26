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
  kSimd,    // CPU: candidate rows staged per bucket, vectorised with omp simd (density)
};

struct EngineEntry {
  const char* name;
  Backend backend;
  Engine engine;
  int default_block;  // GPU threads per block (0 on the CPU)
  int list_batch;     // list engine: entries loaded before use
  bool list_compact;  // list engine: 16-bit offsets where every offset fits
  bool is_default;    // the backend's default: the fastest measured (profiling/RESULTS.md)
  const char* summary;
};

inline constexpr EngineEntry kEngines[] = {
    {"list", Backend::kCuda, Engine::kList, 128, 4, true, true,
     "Verlet list, 4 entries loaded at a time, 16-bit offsets"},
    {"thread", Backend::kCuda, Engine::kThread, 128, 0, false, false,
     "thread per particle over the 9 rows of its 27 buckets"},
    {"warp", Backend::kCuda, Engine::kWarp, 128, 0, false, false,
     "warp per bucket, candidates split over lanes"},
    {"opt2", Backend::kCuda, Engine::kOpt2, 64, 0, false, false,
     "paper opt 2: block per bucket, 27 buckets staged in shared memory"},
    {"opt1", Backend::kCuda, Engine::kOpt1, 64, 0, false, false, "paper opt 1: thread per bucket"},
    {"list-batch1", Backend::kCuda, Engine::kList, 128, 1, true, false,
     "Verlet list, one entry at a time"},
    {"list-batch8", Backend::kCuda, Engine::kList, 128, 8, true, false,
     "Verlet list, 8 entries loaded at a time"},
    {"list-wide", Backend::kCuda, Engine::kList, 128, 4, false, false,
     "Verlet list, 32-bit entries"},
    {"simd", Backend::kCpu, Engine::kSimd, 0, 0, false, true,
     "density by vectorised candidate rows (other stages as opt1)"},
    {"opt1", Backend::kCpu, Engine::kOpt1, 0, 0, false, false,
     "paper opt 1: thread per bucket, every stage"},
};

// The backend's engine of that name ("" = its default); throws std::runtime_error
// naming the engines it has.
const EngineEntry& find_engine(Backend backend, const std::string& name);
// "list (default), thread, warp, ..." for usage and error texts.
std::string engine_names(Backend backend);

}  // namespace mps

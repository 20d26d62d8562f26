// Benchmark helpers of the CUDA backend, free of CUDA types. Without CUDA they report
// that no GPU is available.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mps/solver.hpp"
#include "solver/engine_table.hpp"

namespace mps::bench {

struct Ceilings {
  double copy_gb_s = 0;     // device-to-device copy, bytes read + written per second / 1e9
  double fp32_tflop_s = 0;  // FP32 fused multiply-add rate, 2 flops each
};

// Measured on the current device (median of repeated runs, CUDA events).
Ceilings measure_gpu_ceilings();

// Free device memory now [bytes].
double gpu_free_bytes();

// Milliseconds of one neighbour pass on the solver's current state with another
// engine (CUDA events around the launch); the solver's own engine is kept.
double time_gpu_pass(Solver& solver, Stage stage, const std::string& engine, int block_size);

// Sorts by bucket (each with a list build for the list engine) the solver has made.
long gpu_sort_count(Solver& solver);
// The list engine's entries per particle; for tests, set_gpu_list_capacity makes the
// next rebuild allocate `capacity` (so that its lists come out short and grow back).
int gpu_list_capacity(Solver& solver);
void set_gpu_list_capacity(Solver& solver, int capacity);
// Whether the list engine's passes over the fluid walk its index (EngineEntry::fluid_index,
// where the particles fill the GPU).
bool gpu_fluid_indexed(Solver& solver);

// The parts of a neighbour rebuild on the solver's current state, each the mean of
// `reps` calls (after two warm-up calls) timed with CUDA events, in milliseconds. A
// search of their own runs them, gathering into the solver's spare ping-pong side, so
// the solver's sort, tiles and list stay as they were.
struct RebuildTimes {
  double sort_ms = 0;    // bucket keys, radix sort by bucket, bucket ranges
  double gather_ms = 0;  // every field into the sorted order (and the kept positions)
  double tiles_ms = 0;   // the bucket tiles' cut (the tile builder and engine only)
  // The list build (stats cleared, kernel, stats read back) by each builder, in each
  // form asked for: [builder][0 compact, 1 32-bit].
  double list_ms[kListBuilders][2] = {};
  bool compact_fits = true;  // the compact form held every offset (else it built 32-bit)
  int list_capacity = 0;     // entries per particle the lists were built with
  // Whether the builder also wrote the collision's short list (as the solver's engine
  // does where it has one; the staged and tile builders write none).
  bool short_list[kListBuilders] = {};
};
RebuildTimes time_gpu_rebuild(Solver& solver, int reps);

// The solver's neighbour lists built again, as a rebuild would from its current state,
// by one builder in one form (a search of its own, as above): for the particle with id
// ids[k], the ids it lists, in list order; the list radius; whether the entries were
// compact (a compact request falls back to 32-bit where an offset does not fit).
struct GpuLists {
  std::vector<std::int64_t> ids;
  std::vector<std::vector<std::int64_t>> neighbours;
  double radius = 0;
  bool compact = false;
  // The collision's short list, where the solver has one and the builder writes it
  // (near_radius 0: none).
  std::vector<std::vector<std::int64_t>> near_neighbours;
  double near_radius = 0;
};
GpuLists gpu_neighbour_lists(Solver& solver, ListBuilder builder, bool compact);

}  // namespace mps::bench

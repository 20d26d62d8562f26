// mpsflow-bench: the paper's protocol (first N steps of a case, the density pass only,
// host-device copies excluded) for every CPU and GPU variant in one run, the whole step
// per stage, and each time against the floor set by the card's measured ceilings.
// The parts of a neighbour rebuild (sort, gather, tile cut, each list builder in each
// form) are timed on the default engine's state at 20 points of the run. With
// --rebuilds-from ENGINE=RUNLOG (the run.log of a full run with that engine) each
// density variant also gets its share of the search: the pass plus (sort + gather + its
// tile cut or list build) divided by the steps between rebuilds as they happened in that
// run (every step for an engine that sorts every step).
//   mpsflow-bench CASE [--steps N] [--cpu-steps N] [--no-cpu] [--no-gpu] [--steps-only]
//                      [--rebuild-only] [--rebuild-reps N] [--rebuilds-from ENGINE=LOG]...
//                      [--set k=v]... [--markdown FILE] [--json FILE]
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench/gpu_bench.hpp"
#include "mps/build_info.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "neighbour/bucket_grid.hpp"
#include "solver/engine_table.hpp"

namespace {

using namespace mps;

struct Options {
  std::string case_path;
  std::vector<std::string> overrides;
  int steps = 200;
  int cpu_steps = 200;
  bool cpu = true, gpu = true;
  bool steps_only = false;    // whole steps only, no density variants (scale runs)
  bool rebuild_only = false;  // the rebuild's parts only (no passes, steps or CPU)
  int rebuild_reps = 20;      // calls of each rebuild part per timing (mean)
  // Steps per rebuild of a full run, by engine (--rebuilds-from), and where it came from.
  std::map<std::string, double> steps_per_rebuild;
  std::map<std::string, std::string> rebuilds_source;
  std::string markdown, json;
};

struct Samples {
  std::vector<double> ms;
  double mean() const {
    double s = 0;
    for (double v : ms) s += v;
    return ms.empty() ? 0 : s / double(ms.size());
  }
  double quantile(double q) const {
    if (ms.empty()) return 0;
    std::vector<double> v = ms;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
  }
};

struct Row {
  std::string group, variant;
  Samples s;
  double floor_ms = 0;
};

double now_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Candidates (27-bucket stencil) and pairs within the density radius of the current
// state, counted on the host: the work every density variant must at least examine.
struct PassCount {
  double candidates = 0, pairs = 0, particles = 0;
};

PassCount count_density_pass(Solver& s) {
  const ParticleSet& p = s.host_particles();
  const auto& buckets = s.grid().buckets();
  const double re2 = double(s.constants().re_density) * s.constants().re_density;
  const int stencil = s.grid().stencil();
  double candidates = 0, pairs = 0, particles = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : candidates, pairs, particles)
  for (std::size_t bi = 0; bi < buckets.size(); ++bi) {
    const Bucket& b = buckets[bi];
    for (int i = b.first; i < b.first + b.count; ++i) {
      if (p.type[i] == kInactive) continue;
      particles += 1;
      for (int k = 0; k < stencil; ++k) {
        if (b.neighbour[k] < 0) continue;
        const Bucket& o = buckets[b.neighbour[k]];
        candidates += o.count;
        for (int j = o.first; j < o.first + o.count; ++j) {
          const double r2 = norm2(p.position[j] - p.position[i]);
          pairs += (r2 > 0 && r2 < re2 && p.type[j] != kInactive);
        }
      }
    }
  }
  return {candidates, pairs, particles};
}

// Floor of the density pass: 8 flops per candidate (3 sub, 1 mul, 2 fma, compare),
// 10 more per pair in range (sqrt, divide, adds); least bytes: position + type read
// once (13 B), number density + pressure written once (2 x real).
double density_floor_ms(const PassCount& c, const bench::Ceilings& k) {
  const double flops = 8 * c.candidates + 10 * c.pairs;
  const double bytes = c.particles * (13 + 2 * sizeof(real));
  return std::max(flops / (k.fp32_tflop_s * 1e12), bytes / (k.copy_gb_s * 1e9)) * 1e3;
}

// Floor of a whole step: three neighbour passes (viscosity and gradient about twice
// the density pass's arithmetic per pair) and each particle field read and written once.
double step_floor_ms(const PassCount& c, const bench::Ceilings& k) {
  const double flops = 3 * 8 * c.candidates + (10 + 2 * 20) * c.pairs;
  const double bytes = c.particles * (2 * (2 * sizeof(Vec3) + sizeof(real)) + 2 + 16 + 4);
  return std::max(flops / (k.fp32_tflop_s * 1e12), bytes / (k.copy_gb_s * 1e9)) * 1e3;
}

// One whole-step run of the GPU solver with one engine.
struct StepRun {
  std::string engine;
  Samples step;
  std::map<std::string, double> stage_ms;  // mean per step, CUDA events
  long sorts = 0;
  double bytes_per_particle = 0;
};

struct Report {
  std::string card = "cpu only", date, commit = git_commit(), case_name;
  std::size_t particles = 0;
  std::string grid;
  bench::Ceilings ceilings;
  PassCount count;
  std::vector<Row> rows;
  std::vector<StepRun> step_runs;
  double step_floor = 0;
  std::string rebuild_note;  // the last rebuild timing's list capacity and form
  // Mean ms of each rebuild part (run_rebuild_parts): sort, gather, tiles, then each
  // list builder's compact and 32-bit build.
  std::vector<double> rebuild_ms;
};

struct GpuVariant {
  std::string engine;
  int block;
  std::string label;
};

// Every CUDA engine of the engine table at its default block size, and the block sizes
// the paper and the last rounds compared for opt 2, warp and list.
// List engines that differ only in their builder have the same passes.
bool same_list_passes(const EngineEntry& e, const EngineEntry& f) {
  return e.backend == f.backend && e.engine == Engine::kList && f.engine == Engine::kList &&
         e.list_batch == f.list_batch && e.list_compact == f.list_compact &&
         e.list_lanes == f.list_lanes && e.least_pressure_first == f.least_pressure_first &&
         e.collision_list == f.collision_list && e.list_interleaved == f.list_interleaved;
}

// Passes timed once, under the name of the table's first engine with them.
bool passes_timed_before(std::size_t k) {
  return std::any_of(kEngines, kEngines + k,
                     [&](const EngineEntry& f) { return same_list_passes(kEngines[k], f); });
}

std::vector<GpuVariant> gpu_variants() {
  std::vector<GpuVariant> v;
  for (std::size_t k = 0; k < std::size(kEngines); ++k) {
    const EngineEntry& e = kEngines[k];
    if (e.backend != Backend::kCuda || passes_timed_before(k)) continue;
    std::vector<int> blocks = {e.default_block};
    if (e.engine == Engine::kOpt2) blocks = {16, 32, 64, 128};
    if (e.engine == Engine::kWarp) blocks = {64, 128, 256};
    if (std::string(e.name) == "list") blocks = {64, 128, 256};
    for (int b : blocks)
      v.push_back(
          {e.name, b, "GPU " + std::string(e.name) + " (" + e.summary + "): " + std::to_string(b)});
  }
  return v;
}
const std::vector<GpuVariant> kGpuVariants = gpu_variants();

// The density pass of every variant after each of the first o.steps steps of the
// default solver, on the same state.
void run_density_variants(const Case& c, const Options& o, Report& r) {
  auto s = make_solver(Backend::kCuda, c, {});
  s->update_output_fields();
  std::vector<Row> rows;
  for (const GpuVariant& v : kGpuVariants) {
    rows.push_back({"density", v.label, {}, density_floor_ms(r.count, r.ceilings)});
    for (int w = 0; w < 5; ++w) bench::time_gpu_pass(*s, kDensity, v.engine, v.block);  // warm-up
  }
  for (int k = 0; k < o.steps; ++k) {
    s->step();
    for (std::size_t v = 0; v < rows.size(); ++v)
      rows[v].s.ms.push_back(
          bench::time_gpu_pass(*s, kDensity, kGpuVariants[v].engine, kGpuVariants[v].block));
  }
  r.rows.insert(r.rows.end(), rows.begin(), rows.end());
}

// The first o.steps steps with one engine: wall clock per step (host syncs included),
// GPU time per stage, sorts, and the GPU memory the solver holds.
StepRun run_steps(const Case& c, const Options& o, const std::string& engine, bool graphs,
                  bool one_copy) {
  StepRun run;
  run.engine = engine + (graphs ? "" : ", no graphs") + (one_copy ? ", one copy" : "");
  SolverOptions options;
  options.engine = engine;
  options.cuda_graphs = graphs;
  options.one_copy = one_copy;
  options.profile_stages = true;  // the stage table
  const double free_before = bench::gpu_free_bytes();
  // The physics a run with this engine uses (its bucket skin where the case sets none).
  Case run_case = c;
  run_case.physics = physics_for(Backend::kCuda, options, c.physics, long(c.particles.size()));
  auto s = make_solver(Backend::kCuda, run_case, options);
  s->update_output_fields();  // sorts (and builds the list)
  run.bytes_per_particle = (free_before - bench::gpu_free_bytes()) / double(c.particles.size());
  const long sorts_before = bench::gpu_sort_count(*s);
  s->reset_stage_seconds();
  for (int k = 0; k < o.steps; ++k) {
    const double t0 = now_ms();
    s->step();
    run.step.ms.push_back(now_ms() - t0);
  }
  s->host_particles();  // collects the last step's stage events
  for (int st = 0; st < kNumStages; ++st)
    run.stage_ms[stage_name(st)] = 1e3 * s->stage_seconds()[st] / o.steps;
  run.sorts = bench::gpu_sort_count(*s) - sorts_before;
  return run;
}

// The rebuild's parts (bench::time_gpu_rebuild) on the default engine's state, at 20
// points spread over the first o.steps steps; one row per part.
void run_rebuild_parts(const Case& c, const Options& o, Report& r) {
  Case run_case = c;
  run_case.physics = physics_for(Backend::kCuda, {}, c.physics,
                                 long(c.particles.size()));  // the list engine's skin
  auto s = make_solver(Backend::kCuda, run_case, {});
  s->update_output_fields();
  const char* forms[2] = {"compact", "32-bit"};
  std::vector<Row> rows = {{"rebuild", "sort (bucket keys, CUB radix sort, ranges)", {}, 0},
                           {"rebuild", "gather by bucket (all fields)", {}, 0},
                           {"rebuild", "tile cut", {}, 0}};
  for (int b = 0; b < kListBuilders; ++b)
    for (const char* f : forms)
      rows.push_back({"rebuild",
                      std::string("list build, ") + list_builder_name(ListBuilder(b)) +
                          " builder, " + f + " entries",
                      {},
                      0});
  const int every = std::max(1, o.steps / 20);
  for (int k = 0; k < o.steps; ++k) {
    s->step();
    if (k % every != every - 1) continue;
    const bench::RebuildTimes t = bench::time_gpu_rebuild(*s, o.rebuild_reps);
    std::vector<double> parts = {t.sort_ms, t.gather_ms, t.tiles_ms};
    for (const auto& builder : t.list_ms)
      for (double form_ms : builder) parts.push_back(form_ms);
    for (std::size_t v = 0; v < rows.size(); ++v) rows[v].s.ms.push_back(parts[v]);
    r.rebuild_note = "list capacity " + std::to_string(t.list_capacity) +
                     (t.compact_fits ? "" : "; compact entries did not fit, built 32-bit");
    std::string with_short_list;
    for (int b = 0; b < kListBuilders; ++b)
      if (t.short_list[b])
        with_short_list +=
            std::string(with_short_list.empty() ? "" : ", ") + list_builder_name(ListBuilder(b));
    if (!with_short_list.empty())
      r.rebuild_note += "; the collision's short list written too by the " + with_short_list +
                        " builders (as the default engine's)";
  }
  r.rebuild_ms.clear();
  for (const Row& row : rows) r.rebuild_ms.push_back(row.s.mean());
  r.rows.insert(r.rows.end(), rows.begin(), rows.end());
}

// What one rebuild of the engine costs [ms]: the sort and gather, and its tile cut or
// its list build (compact entries, its own builder).
double rebuild_cost_ms(const EngineEntry& e, const Report& r) {
  double ms = r.rebuild_ms[0] + r.rebuild_ms[1];
  if (e.engine == Engine::kTile) ms += r.rebuild_ms[2];
  if (e.engine == Engine::kList)
    ms += r.rebuild_ms[3 + 2 * int(e.list_builder) + (e.list_compact ? 0 : 1)];
  return ms;
}

// The density rows again with each engine's share of the search added to every sample:
// engines that keep their order between rebuilds (list, tile) at the full run's steps
// per rebuild (skipped without one), the others at a sort every step.
void add_search_share(const Options& o, Report& r) {
  std::vector<Row> rows;
  // add: the row's samples plus the engine's search share, relabelled; nothing where the
  // engine keeps its order and no full run gave its rebuild rate.
  const auto add = [&](const Row& row, const EngineEntry& e, const std::string& variant) {
    const bool keeps = e.engine == Engine::kList || e.engine == Engine::kTile;
    const auto given = o.steps_per_rebuild.find(e.name);
    if (keeps && given == o.steps_per_rebuild.end()) return;
    const double interval = keeps ? given->second : 1.0;
    const double share = rebuild_cost_ms(e, r) / interval;
    Row with = row;
    with.group = "density + search";
    with.variant = variant + (keeps ? " (a rebuild every " + std::to_string(interval).substr(0, 4) +
                                          " steps, " + o.rebuilds_source.at(e.name) + ")"
                                    : " (a sort every step)");
    for (double& ms : with.s.ms) ms += share;
    rows.push_back(with);
  };
  for (const Row& row : r.rows) {
    const auto v = std::find_if(kGpuVariants.begin(), kGpuVariants.end(),
                                [&](const GpuVariant& g) { return g.label == row.variant; });
    if (row.group != "density" || v == kGpuVariants.end()) continue;
    const EngineEntry& timed = find_engine(Backend::kCuda, v->engine);
    add(row, timed, row.variant);
    // The same passes with the other builders (another build), at the default block.
    if (v->block != timed.default_block) continue;
    for (const EngineEntry& e : kEngines)
      if (&e != &timed && same_list_passes(e, timed))
        add(row, e,
            "GPU " + std::string(e.name) + " (" + timed.name + "'s passes, " + e.summary +
                "): " + std::to_string(v->block));
  }
  r.rows.insert(r.rows.end(), rows.begin(), rows.end());
}

// Steps per rebuild from a run.log: "steps     N (now at ...)" and "rebuilds  R sorts".
double read_steps_per_rebuild(const std::string& log) {
  std::ifstream in(log);
  if (!in) throw std::runtime_error("--rebuilds-from: cannot read " + log);
  double steps = 0, rebuilds = 0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "steps") words >> steps;
    if (key == "rebuilds") words >> rebuilds;
  }
  if (!(steps > 0 && rebuilds > 0))
    throw std::runtime_error("--rebuilds-from: " + log + " has no steps and rebuilds lines");
  return steps / rebuilds;
}

void run_gpu(const Case& c, const Options& o, Report& r) {
  r.card = cuda_device_description();
  if (o.rebuild_only) return run_rebuild_parts(c, o, r);
  r.ceilings = bench::measure_gpu_ceilings();
  {
    // The work count needs host bucket ranges: a CPU solver on the same initial state.
    Solver counter(c, {});
    counter.update_output_fields();
    r.count = count_density_pass(counter);
  }
  if (!o.steps_only) {
    run_rebuild_parts(c, o, r);
    run_density_variants(c, o, r);
    add_search_share(o, r);
  }
  r.step_floor = step_floor_ms(r.count, r.ceilings);
  // The default engine beside the list it refines (lanes, the least pressure fused, the collision's
  // own list).
  // With one copy of the fields too (the memory of the largest runs).
  const char* default_engine = find_engine(Backend::kCuda, "").name;
  struct Run {
    const char* engine;
    bool graphs, one_copy;
  };
  const Run runs[] = {{"thread", false, false},      {"thread", true, false},
                      {"list", false, false},        {"list", true, false},
                      {default_engine, true, false}, {default_engine, true, true},
                      {"tile", true, false},         {"tile", true, true}};
  for (const auto& [engine, graphs, one_copy] : runs) {
    r.step_runs.push_back(run_steps(c, o, engine, graphs, one_copy));
    r.rows.push_back({"step",
                      "GPU whole step, engine " + r.step_runs.back().engine + " (wall clock)",
                      r.step_runs.back().step, r.step_floor});
  }
}

void run_cpu(const Case& c, const Options& o, Report& r) {
  Solver s(c, {});
  s.update_output_fields();
  if (r.count.particles == 0) r.count = count_density_pass(s);
  const int all = omp_get_num_procs();
  struct Variant {
    std::string label;
    SolverOptions options;
  };
  std::vector<Variant> variants;
  const std::pair<Schedule, const char*> schedules[] = {{Schedule::kDynamic, "dynamic"},
                                                        {Schedule::kStatic, "static"},
                                                        {Schedule::kGuided, "guided"}};
  for (int threads : {1, all}) {
    for (const auto& [schedule, name] : schedules)
      variants.push_back({"CPU opt 1, " + std::to_string(threads) + " threads, " + name,
                          {threads, schedule, 1, 0, "opt1"}});
    variants.push_back({"CPU SIMD rows, " + std::to_string(threads) + " threads, dynamic",
                        {threads, Schedule::kDynamic, 1, 0, "simd"}});
  }
  std::vector<Row> rows;
  for (const Variant& v : variants) rows.push_back({"density", v.label, {}, 0});
  const SolverOptions stepping{all, Schedule::kDynamic, 1, 0, ""};
  for (int k = 0; k < o.cpu_steps; ++k) {
    s.set_options(stepping);
    s.step();
    for (std::size_t v = 0; v < variants.size(); ++v) {
      s.set_options(variants[v].options);
      const double t0 = now_ms();
      s.neighbour_pass(kDensity);
      rows[v].s.ms.push_back(now_ms() - t0);
    }
  }
  r.rows.insert(r.rows.end(), rows.begin(), rows.end());
}

std::string markdown(const Report& r, const Options& o) {
  std::ostringstream m;
  m << std::fixed;
  m << "### " << r.case_name << ": " << r.particles << " particles, " << r.grid << "\n\n"
    << "card: " << r.card << "; date " << r.date << "; commit " << r.commit << "\n"
    << "command: `mpsflow-bench " << o.case_path << " --steps " << o.steps << " --cpu-steps "
    << o.cpu_steps << (o.rebuild_only ? " --rebuild-only" : "") << " --rebuild-reps "
    << o.rebuild_reps;
  for (const auto& [engine, log] : o.rebuilds_source)
    m << " --rebuilds-from " << engine << "=" << log;
  m << "`\n\n";
  if (r.ceilings.copy_gb_s > 0)
    m << "measured ceilings: copy " << std::setprecision(0) << r.ceilings.copy_gb_s
      << " GB/s, FP32 " << std::setprecision(1) << r.ceilings.fp32_tflop_s << " TFLOP/s\n";
  if (!r.rebuild_note.empty())
    m << "rebuild parts (mean of " << o.rebuild_reps
      << " calls each, at 20 points of the run): " << r.rebuild_note << "\n";
  m << "density pass work: " << std::setprecision(2) << r.count.candidates / 1e6 << "M candidates, "
    << r.count.pairs / 1e6 << "M pairs in range\n\n";
  m << "| pass | variant | mean ms (steps) | median ms | p10-p90 ms | floor ms | x floor |\n"
    << "|---|---|---|---|---|---|---|\n";
  for (const Row& row : r.rows) {
    m << "| " << row.group << " | " << row.variant << " | " << std::setprecision(4) << row.s.mean()
      << " (" << row.s.ms.size() << ") | " << row.s.quantile(0.5) << " | " << row.s.quantile(0.1)
      << "-" << row.s.quantile(0.9) << " | ";
    if (row.floor_ms > 0)
      m << row.floor_ms << " | " << std::setprecision(1) << row.s.quantile(0.5) / row.floor_ms;
    else
      m << "- | -";
    m << " |\n";
  }
  for (const StepRun& run : r.step_runs) {
    const double ms = run.step.quantile(0.5);
    m << "\nwhole step, engine " << run.engine << " (median): " << std::setprecision(4) << ms
      << " ms = " << std::setprecision(3) << std::scientific << double(r.particles) / (ms * 1e-3)
      << std::fixed << " particle-steps/s; " << run.sorts << " sorts in " << run.step.ms.size()
      << " steps; GPU memory " << std::setprecision(0) << run.bytes_per_particle
      << " bytes per particle\n";
  }
  if (!r.step_runs.empty()) {
    m << "\nGPU step per stage (CUDA events, mean ms per step; the sort includes the list "
         "build; the max speed is reduced inside the gradient stage's correction, its row is "
         "the wait for the step's end):\n\n| stage |";
    for (const StepRun& run : r.step_runs) m << " " << run.engine << " |";
    m << "\n|---|";
    for (std::size_t k = 0; k < r.step_runs.size(); ++k) m << "---|";
    m << "\n";
    for (const auto& [name, unused] : r.step_runs.front().stage_ms) {
      m << "| " << name << " |";
      for (const StepRun& run : r.step_runs)
        m << " " << std::setprecision(4) << run.stage_ms.at(name) << " |";
      m << "\n";
    }
  }
  return m.str();
}

std::string json(const Report& r) {
  std::ostringstream j;
  j << "{\n  \"card\": \"" << r.card << "\",\n  \"date\": \"" << r.date << "\",\n  \"commit\": \""
    << r.commit << "\",\n  \"case\": \"" << r.case_name << "\",\n  \"particles\": " << r.particles
    << ",\n  \"copy_gb_s\": " << r.ceilings.copy_gb_s
    << ",\n  \"fp32_tflop_s\": " << r.ceilings.fp32_tflop_s
    << ",\n  \"candidates\": " << r.count.candidates << ",\n  \"pairs\": " << r.count.pairs
    << ",\n  \"rows\": [\n";
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    const Row& row = r.rows[k];
    j << "    {\"pass\": \"" << row.group << "\", \"variant\": \"" << row.variant
      << "\", \"mean_ms\": " << row.s.mean() << ", \"median_ms\": " << row.s.quantile(0.5)
      << ", \"p10_ms\": " << row.s.quantile(0.1) << ", \"p90_ms\": " << row.s.quantile(0.9)
      << ", \"floor_ms\": " << row.floor_ms << ", \"samples\": " << row.s.ms.size() << "}"
      << (k + 1 < r.rows.size() ? "," : "") << "\n";
  }
  j << "  ],\n  \"gpu_steps\": [";
  for (std::size_t k = 0; k < r.step_runs.size(); ++k) {
    const StepRun& run = r.step_runs[k];
    j << (k ? ", " : "") << "{\"engine\": \"" << run.engine
      << "\", \"median_ms\": " << run.step.quantile(0.5) << ", \"sorts\": " << run.sorts
      << ", \"bytes_per_particle\": " << run.bytes_per_particle << ", \"stage_ms\": {";
    bool first = true;
    for (const auto& [name, ms] : run.stage_ms) {
      j << (first ? "" : ", ") << "\"" << name << "\": " << ms;
      first = false;
    }
    j << "}}";
  }
  j << "]\n}\n";
  return j.str();
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--steps")
      o.steps = std::stoi(next());
    else if (a == "--cpu-steps")
      o.cpu_steps = std::stoi(next());
    else if (a == "--no-cpu")
      o.cpu = false;
    else if (a == "--no-gpu")
      o.gpu = false;
    else if (a == "--steps-only")
      o.steps_only = true;
    else if (a == "--rebuild-only")
      o.rebuild_only = true;
    else if (a == "--rebuild-reps")
      o.rebuild_reps = std::stoi(next());
    else if (a == "--rebuilds-from") {
      const std::string v = next();
      const std::size_t eq = v.find('=');
      if (eq == std::string::npos) throw std::runtime_error("--rebuilds-from needs ENGINE=RUNLOG");
      const std::string engine = v.substr(0, eq);
      find_engine(Backend::kCuda, engine);  // throws for an unknown engine
      o.steps_per_rebuild[engine] = read_steps_per_rebuild(v.substr(eq + 1));
      o.rebuilds_source[engine] = v.substr(eq + 1);
    } else if (a == "--set")
      o.overrides.push_back(next());
    else if (a == "--markdown")
      o.markdown = next();
    else if (a == "--json")
      o.json = next();
    else if (o.case_path.empty())
      o.case_path = a;
    else
      throw std::runtime_error("unexpected argument " + a);
  }
  if (o.case_path.empty()) throw std::runtime_error("usage: mpsflow-bench CASE [options]");
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options o = parse(argc, argv);
    const Case c = load_case(o.case_path, o.overrides);
    Report r;
    char date[32];
    const std::time_t t = std::time(nullptr);
    std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
    r.date = date;
    r.case_name = c.name;
    r.particles = c.particles.size();
    r.grid = BucketGrid(c.physics).describe();
    if (o.gpu && cuda_device_count() > 0) run_gpu(c, o, r);
    if (o.cpu && o.cpu_steps > 0 && !o.rebuild_only) run_cpu(c, o, r);
    const std::string md = markdown(r, o);
    std::cout << md;
    if (!o.markdown.empty()) std::ofstream(o.markdown) << md;
    if (!o.json.empty()) std::ofstream(o.json) << json(r);
  } catch (const std::exception& e) {
    std::cerr << "mpsflow-bench: " << e.what() << "\n";
    return 1;
  }
}

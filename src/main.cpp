// mpsflow command line: `mpsflow run CASE [options]`.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/runner.hpp"
#include "solver/engine_table.hpp"
#ifdef MPS_HAVE_MPI
#include "app/distributed_run.hpp"
#endif

namespace {

const char* kUsageText = R"(usage: mpsflow run CASE [options]
       mpsflow run --restart CHECKPOINT [options]

options:
  --out DIR                 output folder (default out/<case name>)
  --backend auto|cpu|cuda   default auto: cuda when a GPU is present, else cpu
  --threads N               OpenMP threads of the CPU path (default: all)
  --schedule dynamic|static|guided[,CHUNK]   OpenMP schedule of loop-1 (default dynamic,1)
  --engine NAME             neighbour engine (the engines are listed below)
  --block-size N            CUDA block size of the engine (opt2: 16, 32, 64, 128)
  --no-graphs               CUDA: launch each stage on its own instead of replaying a
                            step's stages as one CUDA graph (per-stage NVTX ranges)
  --profile-stages          CUDA: time every stage with CUDA events for run.log's
                            seconds per stage (costs a little each step, and the steps
                            launch from the host; the CPU path always times its stages)
  --host-steps              CUDA: launch every step from the host instead of the steps
                            from one rebuild to the next in one CUDA graph that loops
                            on the GPU (the same results bit for bit)
  --one-copy                CUDA: one copy of the particle fields on the GPU, the sort
                            gathering them one at a time (about 60 bytes a particle
                            less, a slower rebuild; chosen by itself where two copies do
                            not fit)
  --end-time T              physical end time [s] (default: the case's time.end; kept
                            in the case text, so a restart runs to the same end)
  --steps N                 stop at step N (counted from the run's start, restarts included)
  --set key=value           override a case key (repeatable), e.g. --set physics.sound_speed=15
  --checkpoint-every N[m]   checkpoint every N steps, or every N minutes with the suffix m;
                            the newest two checkpoint_*.h5 of the folder are kept
  --restart FILE            continue from a checkpoint (or last_good.h5) in its folder (or
                            --out DIR); the case and its --set overrides come from the file,
                            further --set options apply on top
  --overwrite               replace the run already in the output folder
  --quiet                   no summary or progress

SIGINT or SIGTERM writes a checkpoint and stops (a second signal stops at once).

exit status: 0 finished, 1 usage error, 2 bad case, checkpoint or output folder,
  3 fault (non-finite or exploding state; last_good.h5 written), 128 + signal number
  when stopped by SIGINT (130) or SIGTERM (143) after writing a checkpoint
)";

// The usage text, with the engine table (src/solver/engine_table.hpp).
std::string usage() {
  std::string text = kUsageText;
  text += "\nengines (--engine):\n";
  for (const mps::EngineEntry& e : mps::kEngines) {
    char head[64];  // the backend and a short name padded, as a column
    std::snprintf(head, sizeof head, "  %-4s %-12s ",
                  e.backend == mps::Backend::kCuda ? "cuda" : "cpu", e.name);
    text += std::string(head) + e.summary + (e.is_default ? " (default)" : "") + "\n";
  }
  return text;
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

long to_long(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  long x = 0;
  try {
    x = std::stol(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty())
    throw UsageError(flag + " expects an integer, got '" + v + "'");
  return x;
}

double to_double(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty()) throw UsageError(flag + " expects a number, got '" + v + "'");
  return x;
}

mps::Schedule parse_schedule(const std::string& v, int& chunk) {
  const std::size_t comma = v.find(',');
  const std::string kind = v.substr(0, comma);
  if (comma != std::string::npos) chunk = int(to_long("--schedule", v.substr(comma + 1)));
  if (kind == "dynamic") return mps::Schedule::kDynamic;
  if (kind == "static") return mps::Schedule::kStatic;
  if (kind == "guided") return mps::Schedule::kGuided;
  throw UsageError("--schedule expects dynamic, static or guided, got '" + v + "'");
}

mps::RunOptions parse_run(const std::vector<std::string>& args) {
  mps::RunOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--out")
      o.out_dir = value();
    else if (a == "--backend") {
      const std::string v = value();
      if (v == "auto")
        o.backend = mps::BackendChoice::kAuto;
      else if (v == "cpu")
        o.backend = mps::BackendChoice::kCpu;
      else if (v == "cuda")
        o.backend = mps::BackendChoice::kCuda;
      else
        throw UsageError("--backend expects auto, cpu or cuda, got '" + v + "'");
    } else if (a == "--threads") {
      o.solver.threads = int(to_long(a, value()));
      if (o.solver.threads < 1) throw UsageError("--threads must be >= 1");
    } else if (a == "--schedule")
      o.solver.schedule = parse_schedule(value(), o.solver.chunk);
    else if (a == "--engine")
      o.solver.engine = value();
    else if (a == "--no-graphs")
      o.solver.cuda_graphs = false;
    else if (a == "--profile-stages")
      o.solver.profile_stages = true;
    else if (a == "--host-steps")
      o.solver.steps_on_gpu = false;
    else if (a == "--one-copy")
      o.solver.one_copy = true;
    else if (a == "--block-size")
      o.solver.block_size = int(to_long(a, value()));
    else if (a == "--end-time") {
      o.end_time = to_double(a, value());
      if (!(o.end_time > 0)) throw UsageError("--end-time must be > 0");
    } else if (a == "--steps") {
      o.max_steps = to_long(a, value());
      if (o.max_steps < 0) throw UsageError("--steps must be >= 0");
    } else if (a == "--set")
      o.overrides.push_back(value());
    else if (a == "--checkpoint-every") {
      std::string v = value();
      if (!v.empty() && v.back() == 'm')
        o.checkpoint_every_minutes = to_double(a, v.substr(0, v.size() - 1));
      else
        o.checkpoint_every_steps = to_long(a, v);
      if (!(o.checkpoint_every_minutes > 0) && o.checkpoint_every_steps <= 0)
        throw UsageError("--checkpoint-every must be > 0, got '" + v + "'");
    } else if (a == "--restart")
      o.restart = value();
    else if (a == "--overwrite")
      o.overwrite = true;
    else if (a == "--quiet")
      o.quiet = true;
    else if (a.rfind("--", 0) == 0)
      throw UsageError("unknown option '" + a + "'");
    else if (o.case_path.empty())
      o.case_path = a;
    else
      throw UsageError("unexpected argument '" + a + "'");
  }
  if (o.case_path.empty() && o.restart.empty()) throw UsageError("run needs a CASE file");
  if (!o.case_path.empty() && !o.restart.empty())
    throw UsageError("give a CASE file or --restart, not both (a checkpoint holds its case)");
  return o;
}

}  // namespace

// Under mpirun with several ranks the run is decomposed (src/mpi); one rank runs alone.
// Either way the same run driver runs it, with every option.
int run(const mps::RunOptions& options, int ranks) {
#ifdef MPS_HAVE_MPI
  if (ranks > 1) return mps::run_distributed(options);
#endif
  (void)ranks;
  return mps::run_case(options);
}

int main(int argc, char** argv) {
#ifdef MPS_HAVE_MPI
  mps::MpiSession mpi(&argc, &argv);  // finalises when main returns
  const int ranks = mpi.size();
#else
  const int ranks = 1;
#endif
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << usage();
    return args.empty() ? 1 : 0;
  }
  try {
    if (args[0] == "run") return run(parse_run({args.begin() + 1, args.end()}), ranks);
    throw UsageError("unknown command '" + args[0] + "'");
  } catch (const UsageError& e) {
    std::cerr << "mpsflow: " << e.what() << "\n\n" << usage();
    return 1;
  }
}

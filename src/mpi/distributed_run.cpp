#include "mpi/distributed_run.hpp"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "mpi/gather.hpp"
#include "mpi/halo_exchange.hpp"
#include "mpi/rank_solver.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/io.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace fs = std::filesystem;

namespace mps {

// A plain `mpsflow run` (not started by a launcher) stays out of MPI: a singleton
// MPI_Init costs start-up time and installs its own signal handlers.
bool started_by_mpi_launcher() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

MpiSession::MpiSession(int* argc, char*** argv) : active_(started_by_mpi_launcher()) {
  if (!active_) return;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
}

MpiSession::~MpiSession() {
  if (active_) MPI_Finalize();
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The world's view of a run: who we are and how many.
struct World {
  MPI_Comm comm = MPI_COMM_WORLD;
  int rank = 0, size = 1;
  bool root() const { return rank == 0; }
};

// The message of what fn throws, "" when it returns.
template <class Fn>
std::string attempt(Fn&& fn) {
  try {
    fn();
    return "";
  } catch (const std::exception& e) {
    return e.what();
  }
}

// Collective: true when no rank has an error; otherwise the lowest failing rank prints
// its message, so that a bad case reads once however many ranks saw it.
bool all_ok(const World& w, const std::string& error) {
  int mine = error.empty() ? w.size : w.rank, first = w.size;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, w.comm);
  if (first == w.size) return true;
  if (w.rank == first) std::cerr << "mpsflow: error: " << error << "\n";
  return false;
}

bool is_run_output(const fs::path& file) {
  const std::string name = file.filename().string();
  return name.rfind("snap_", 0) == 0 || name.rfind("checkpoint_", 0) == 0 ||
         name == "particles.xmf" || name == "run.log" || name == "last_good.h5";
}

// Rank 0's part: the output folder exists and holds no other run (unless overwrite).
void prepare_output(const fs::path& out, bool overwrite) {
  fs::create_directories(out);
  for (const auto& e : fs::directory_iterator(out)) {
    if (!is_run_output(e.path())) continue;
    if (!overwrite)
      throw std::runtime_error(
          "output folder '" + out.string() +
          "' already holds a run; pass --overwrite to replace it, or --out DIR");
    fs::remove(e.path());
  }
}

Backend backend_of(BackendChoice choice) {
  if (choice == BackendChoice::kCpu) return Backend::kCpu;
  if (choice == BackendChoice::kCuda) return Backend::kCuda;
  return cuda_device_count() > 0 ? Backend::kCuda : Backend::kCpu;
}

int omp_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

std::string summary(const Case& c, const Solver& s, const World& w, const std::string& slabs) {
  std::ostringstream o;
  o << run_summary(c, s) << "ranks     " << w.size << " x " << omp_threads() << " threads, backend "
    << s.backend_name() << "\n"
    << "slabs     " << slabs << " (rebalanced every " << kRebalanceEvery << " steps)\n";
  return o.str();
}

// Progress lines on rank 0: every 0.5 s on a terminal, every 10 s otherwise.
class Progress {
 public:
  Progress(bool on, double end_time) : on_(on), end_(end_time), tty_(isatty(2)) {}
  void print(const Solver& s, bool force) {
    const double now = seconds_since(start_);
    if (!on_ || (!force && now - last_ < (tty_ ? 0.5 : 10.0))) return;
    const double rate = double(s.step_count() - last_step_) / std::max(1e-9, now - last_);
    char line[160];
    std::snprintf(line, sizeof line, "step %8ld  t %.4f / %.4f s  dt %.3e  %.1f steps/s",
                  s.step_count(), s.time(), end_, s.dt(), rate);
    std::cerr << (tty_ ? "\r" : "") << line << (tty_ ? "" : "\n") << std::flush;
    last_ = now;
    last_step_ = s.step_count();
    if (force && tty_) std::cerr << "\n";
  }

 private:
  bool on_;
  double end_;
  bool tty_;
  Clock::time_point start_ = Clock::now();
  double last_ = 0;
  long last_step_ = 0;
};

// One rank's share of a run, and what it writes.
class DistributedRun {
 public:
  DistributedRun(const World& w, const RunOptions& opt) : w_(w), opt_(opt) {}
  int run();

 private:
  bool setup();
  bool snapshot();
  int step_loop();
  void rebalance();
  void report(double wall);
  long global_count(std::int8_t type);

  World w_;
  const RunOptions& opt_;
  Case case_;
  fs::path out_;
  std::unique_ptr<HaloExchange> exchange_;  // declared first: outlives the solver
  std::unique_ptr<Solver> solver_;
  std::unique_ptr<SnapshotWriter> writer_;
  std::string head_, outcome_ = "finished";
  std::vector<std::string> rebalances_;
};

bool DistributedRun::setup() {
  if (!all_ok(w_, opt_.restart.empty() ? "" : "--restart needs a single rank in this version"))
    return false;
  if (!all_ok(w_, attempt([&] { case_ = load_case(opt_.case_path, opt_.overrides); })))
    return false;
  if (opt_.end_time > 0) case_.run.end_time = opt_.end_time;
  out_ = opt_.out_dir.empty() ? fs::path("out") / case_.name : fs::path(opt_.out_dir);
  if (!all_ok(w_, w_.root() ? attempt([&] { prepare_output(out_, opt_.overwrite); }) : ""))
    return false;
  std::string slabs;
  std::optional<Decomposition> d;
  const std::string error = attempt([&] {
    d = balanced_decomposition(case_, w_.size);
    solver_ = make_rank_solver(case_, *d, w_.rank, backend_of(opt_.backend), opt_.solver);
    slabs = d->describe(column_counts(case_.particles, solver_->grid().geometry()));
    if (w_.root()) writer_ = std::make_unique<SnapshotWriter>(out_.string(), case_.physics.dim);
  });
  if (!all_ok(w_, error)) return false;
  exchange_ = attach_exchange(w_.comm, case_, *d, *solver_);
  head_ = summary(case_, *solver_, w_, slabs);
  if (w_.root() && !opt_.quiet) std::cout << head_ << std::flush;
  return true;
}

// Collective: a fresh halo gives the owned particles full neighbourhoods for the output
// fields; rank 0 writes the gathered set. False (on every rank) when writing failed.
bool DistributedRun::snapshot() {
  Solver& s = *solver_;
  exchange_->at(StepHooks::kStepBegin, s);
  s.update_output_fields();
  const ParticleSet all = gather_particles(w_.comm, exchange_->owned(s));
  std::string error;
  if (w_.root()) error = attempt([&] { writer_->write(all, {s.time(), s.step_count(), s.dt()}); });
  return all_ok(w_, error);
}

void DistributedRun::rebalance() {
  const std::vector<int> before = exchange_->decomposition().cuts();
  const std::vector<long> counts = exchange_->rebalance(*solver_);
  const Decomposition& d = exchange_->decomposition();
  if (d.cuts() == before) return;
  const std::string line =
      "step " + std::to_string(solver_->step_count()) + ": slabs " + d.describe(counts);
  rebalances_.push_back(line);
  if (w_.root() && !opt_.quiet) std::cout << "rebalance " << line << "\n" << std::flush;
}

long DistributedRun::global_count(std::int8_t type) {
  long n = long(exchange_->owned(*solver_).count(type));
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_LONG, MPI_SUM, w_.comm);
  return n;
}

// The case's time loop, as run_case's; the speed is global, so all ranks stop together.
int DistributedRun::step_loop() {
  Solver& s = *solver_;
  if (!snapshot()) return 2;
  double next_output = case_.run.output_interval;
  long last_snapshot_step = s.step_count();
  Progress progress(w_.root() && !opt_.quiet, case_.run.end_time);
  const double eps = 1e-9 * case_.run.end_time;
  while (s.time() < case_.run.end_time - eps &&
         (opt_.max_steps < 0 || s.step_count() < opt_.max_steps)) {
    if (s.step_count() > 0 && s.step_count() % kRebalanceEvery == 0) rebalance();
    s.step();
    const double speed = s.last_max_speed();
    if (!std::isfinite(speed) || speed > case_.physics.sound_speed) {
      outcome_ = "fault at step " + std::to_string(s.step_count()) + ": largest fluid speed " +
                 std::to_string(speed) + " m/s (lower time.acoustic or time.dt)";
      if (w_.root()) std::cerr << "\nmpsflow: error: " << outcome_ << "\n";
      return 3;
    }
    if (s.time() >= next_output - eps) {
      if (!snapshot()) return 2;
      last_snapshot_step = s.step_count();
      while (next_output <= s.time() + eps) next_output += case_.run.output_interval;
    }
    progress.print(s, false);
  }
  progress.print(s, true);
  if (last_snapshot_step != s.step_count() && !snapshot()) return 2;
  return 0;
}

// The end-of-run line and run.log (rank 0), with the slowest rank's stage and halo times.
void DistributedRun::report(double wall) {
  Solver& s = *solver_;
  std::array<double, kNumStages + 1> seconds{};
  std::copy(s.stage_seconds().begin(), s.stage_seconds().end(), seconds.begin());
  seconds[kNumStages] = exchange_->seconds();
  MPI_Allreduce(MPI_IN_PLACE, seconds.data(), kNumStages + 1, MPI_DOUBLE, MPI_MAX, w_.comm);
  const long inactive = global_count(kInactive);
  if (!w_.root()) return;
  const double steps = double(std::max(1L, s.step_count()));
  std::ostringstream halo;
  halo << seconds[kNumStages] / steps * 1e3 << " ms/step in the halo exchange (slowest rank), "
       << wall / steps * 1e3 << " ms/step in all";
  if (!opt_.quiet)
    std::cout << "done: " << s.step_count() << " steps, t = " << s.time() << " s, "
              << writer_->count() << " snapshots in " << out_.string() << ", " << inactive
              << " particles left the domain, " << wall << " s wall\n"
              << "halo: " << halo.str() << "\n";
  std::ofstream log(out_ / "run.log");
  log << "mpsflow " << MPS_VERSION << " (commit " << MPS_GIT_COMMIT << ")\n"
      << head_ << "\noutcome   " << outcome_ << "\nsteps     " << s.step_count() << "\ntime      "
      << s.time() << " s\nwall      " << wall << " s\nhalo      " << halo.str()
      << "\n\nrebalances:\n";
  for (const std::string& line : rebalances_) log << "  " << line << "\n";
  log << "\nseconds per stage (slowest rank):\n";
  for (int k = 0; k < kNumStages; ++k) log << "  " << stage_name(k) << " " << seconds[k] << "\n";
  log << "\ncase text:\n" << case_.text << "\n";
}

int DistributedRun::run() {
  if (!setup()) return 2;
  const auto t0 = Clock::now();
  const int code = step_loop();
  if (code == 2) outcome_ = "error: writing a snapshot failed";
  report(seconds_since(t0));
  return code;
}

}  // namespace

int run_distributed(const RunOptions& options) {
  World w;
  MPI_Comm_rank(w.comm, &w.rank);
  MPI_Comm_size(w.comm, &w.size);
  return DistributedRun(w, options).run();
}

}  // namespace mps

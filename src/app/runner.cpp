#include "app/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "app/probes.hpp"
#include "app/world.hpp"
#include "io/file_share.hpp"
#include "mps/build_info.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/io.hpp"
#include "neighbour/bucket_grid.hpp"
#include "solver/engine_table.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace fs = std::filesystem;

namespace mps {
namespace {

std::atomic<int> g_signal{0};
// The first signal asks for a checkpoint; a second one kills at once (default action).
extern "C" void on_signal(int sig) {
  g_signal = sig;
  std::signal(sig, SIG_DFL);
}

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Backend resolve_backend(BackendChoice choice) {
  if (choice == BackendChoice::kCpu) return Backend::kCpu;
  if (choice == BackendChoice::kCuda) return Backend::kCuda;
  return cuda_device_count() > 0 ? Backend::kCuda : Backend::kCpu;
}

bool is_run_file(const std::string& name) {
  return name.rfind("snap_", 0) == 0 || name.rfind("checkpoint_", 0) == 0 ||
         name == "particles.xmf" || name == "run.log" || name == "last_good.h5" ||
         name == "probes.csv";
}

bool has_run_output(const fs::path& dir) {
  if (!fs::is_directory(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (is_run_file(e.path().filename().string())) return true;
  return false;
}

void clear_run_output(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (is_run_file(e.path().filename().string())) fs::remove(e.path());
}

std::string exact(double x) {
  std::ostringstream o;
  o.precision(std::numeric_limits<double>::max_digits10);
  o << x;
  return o.str();
}

// Case::text keeps the overrides as trailing "# --set key=value" comment lines; a
// restart splits them off and applies them again, so the run continues unchanged.
void split_overrides(const std::string& stored, std::string& text,
                     std::vector<std::string>& overrides) {
  const std::string marker = "# --set ";
  std::vector<std::string> found;
  std::size_t end = stored.size();  // the text kept is stored[0, end)
  while (end > 0) {
    const std::size_t newline = end >= 2 ? stored.rfind('\n', end - 2) : std::string::npos;
    const std::size_t from = newline == std::string::npos ? 0 : newline + 1;
    std::string line = stored.substr(from, end - from);
    if (line.rfind(marker, 0) != 0) break;
    if (line.back() == '\n') line.pop_back();
    found.insert(found.begin(), line.substr(marker.size()));
    end = from;
  }
  text = stored.substr(0, end);
  overrides.insert(overrides.begin(), found.begin(), found.end());
}

// What a run starts from: the case, and every particle of the run (generated or read
// from the checkpoint) with the state it is at.
struct Inputs {
  Case c;
  bool restart = false;
  CheckpointState state;
  ParticleSet particles;
};

// The case of a fresh run, or the case and state stored in a checkpoint. --end-time
// becomes an override so that it is kept in the case text and survives a restart.
Inputs load_inputs(const RunOptions& opt, Backend backend) {
  Inputs in;
  std::vector<std::string> overrides = opt.overrides;
  if (opt.end_time > 0) overrides.push_back("time.end=" + exact(opt.end_time));
  if (opt.restart.empty()) {
    ParticleBudget budget;  // a GPU run keeps fewer host copies than the CPU's stages
    if (backend == Backend::kCuda) budget.host_bytes_per_particle = ParticleBudget::kGpuRunBytes;
    in.c = load_case(opt.case_path, overrides, budget);
    in.particles = std::move(in.c.particles);
    return in;
  }
  in.restart = true;
  read_checkpoint(opt.restart, in.particles, in.state);
  std::string text;
  split_overrides(in.state.case_text, text, overrides);
  in.c = parse_case(text, in.state.case_path, overrides, Particles::kNone);
  return in;
}

// A restart may change the time settings (--set time.dt=0 after a fault): the stored dt
// is kept unless the new case limits it, so an unchanged case continues bit for bit.
double restart_dt(const PhysicsParams& p, double stored) {
  if (p.dt_fixed > 0) return p.dt_fixed;
  return std::min({stored, p.dt_max, p.acoustic * p.l0 / p.sound_speed});
}

fs::path restart_folder(const RunOptions& opt) {
  const fs::path dir = fs::path(opt.restart).parent_path();
  return dir.empty() ? fs::path(".") : dir;
}

// A restart continues the checkpoint's folder unless --out names another one.
fs::path output_folder(const RunOptions& opt, const Case& c) {
  if (!opt.out_dir.empty()) return opt.out_dir;
  if (!opt.restart.empty()) return restart_folder(opt);
  return fs::path("out") / c.name;
}

bool continues_folder(const RunOptions& opt, const fs::path& out) {
  std::error_code ec;
  return !opt.restart.empty() && fs::equivalent(out, restart_folder(opt), ec);
}

// Keeps the newest two checkpoints of the folder, including those of an earlier,
// interrupted part of the run. share: the ranks write each file together (collective);
// its root keeps the folder.
class CheckpointKeeper {
 public:
  CheckpointKeeper(fs::path dir, const FileShare* share)
      : dir_(std::move(dir)), share_(share), root_(share == nullptr || share->root()) {
    if (!root_) return;
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("checkpoint_", 0) == 0 && e.path().extension() == ".h5")
        kept_.push_back(e.path());
    }
    std::sort(kept_.begin(), kept_.end());  // zero-padded step numbers sort by step
  }
  void write(const ParticleSet& p, const CheckpointState& st) {
    char name[64];
    std::snprintf(name, sizeof name, "checkpoint_%010ld.h5", st.step);
    const fs::path path = dir_ / name;
    write_checkpoint(path.string(), p, st, share_);
    if (!root_) return;
    if (std::find(kept_.begin(), kept_.end(), path) == kept_.end()) {
      kept_.insert(std::upper_bound(kept_.begin(), kept_.end(), path), path);
    }
    while (kept_.size() > 2) {
      fs::remove(kept_.front());
      kept_.erase(kept_.begin());
    }
  }

 private:
  fs::path dir_;
  const FileShare* share_;
  bool root_;
  std::vector<fs::path> kept_;
};

// A terminal gets one line rewritten twice a second; a pipe or file one line per 10 s.
class Progress {
 public:
  // quiet: no lines (ranks other than 0 are quiet).
  Progress(bool quiet, double end_time, long max_steps, bool show_active)
      : quiet_(quiet),
        end_(end_time),
        max_steps_(max_steps),
        tty_(isatty(2)),
        show_active_(show_active) {}
  void maybe_print(const Solver& s, bool force) {
    if (quiet_) return;
    const double now = seconds_since(start_);
    if (!force && now - last_ < (tty_ ? 0.5 : 10.0)) return;
    const double rate = double(s.step_count() - last_step_) / std::max(1e-9, now - last_);
    char line[256];
    // The active count is this rank's: shown on one rank only.
    const std::string active =
        show_active_ ? "  " + std::to_string(s.active_count()) + " active" : "";
    std::snprintf(line, sizeof line,
                  "step %8ld  t %.4f / %.4f s  dt %.3e  %.1f steps/s%s  ETA %.0f s", s.step_count(),
                  s.time(), end_, s.dt(), rate, active.c_str(), eta(s, rate));
    // On a terminal, \r and "erase to the end of the line" rewrite the line in place.
    std::cerr << (tty_ ? "\r" : "") << line << (tty_ ? "\033[K" : "\n") << std::flush;
    last_ = now;
    last_step_ = s.step_count();
  }
  void finish() {
    if (!quiet_ && tty_) std::cerr << "\n";
  }

 private:
  double eta(const Solver& s, double rate) const {
    if (rate <= 0) return 0;
    double steps_left = (end_ - s.time()) / s.dt();
    if (max_steps_ >= 0) steps_left = std::min(steps_left, double(max_steps_ - s.step_count()));
    return std::max(0.0, steps_left / rate);
  }
  bool quiet_;
  double end_;
  long max_steps_;
  bool tty_;
  bool show_active_;
  Clock::time_point start_ = Clock::now();
  double last_ = 0;
  long last_step_ = 0;
};

double fluid_speed(const ParticleSet& p, std::size_t i) {
  const Vec3 r = p.position[i];
  const double sp = std::sqrt(double(norm2(p.velocity[i])));
  const bool finite = std::isfinite(sp) && std::isfinite(double(r.x + r.y + r.z));
  return finite ? sp : std::numeric_limits<double>::infinity();
}

// A fault: non-finite state or a speed above the sound speed. Names the fastest particles.
std::string describe_fault(const ParticleSet& p, const Solver& s, double max_speed) {
  std::vector<std::pair<double, std::size_t>> fastest;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) fastest.emplace_back(fluid_speed(p, i), i);
  const std::size_t listed = std::min<std::size_t>(5, fastest.size());
  std::partial_sort(fastest.begin(), fastest.begin() + long(listed), fastest.end(),
                    std::greater<>());
  std::ostringstream o;
  o << "step " << s.step_count() << " (t = " << s.time() << " s): "
    << (std::isfinite(max_speed)
            ? "largest fluid speed " + std::to_string(max_speed) + " m/s exceeds the sound speed " +
                  std::to_string(s.params().sound_speed) + " m/s"
            : std::string("non-finite velocity or position"));
  for (std::size_t k = 0; k < listed; ++k) {
    const std::size_t i = fastest[k].second;
    o << (k ? ", " : "; fastest particles: ") << "id " << p.id[i] << " at (" << p.position[i].x
      << ", " << p.position[i].y << ", " << p.position[i].z << ") speed " << fastest[k].first;
  }
  o << ". Likely cause: dt too large for the sound speed (lower time.acoustic or time.dt), "
       "or a sound speed too low for this flow (raise physics.sound_speed).";
  return o.str();
}

// Inactive particles per domain face they left through ("x max 3, z max 1").
std::string domain_exits(const ParticleSet& p, const PhysicsParams& k) {
  std::array<long, 7> count{};  // x min, x max, y min, ..., non-finite
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kInactive) continue;
    const std::array<real, 3> r = {p.position[i].x, p.position[i].y, p.position[i].z};
    int face = 6;
    // The tests of bucket_of(), in the same precision: a particle on the upper face left.
    for (int a = 0; a < k.dim && face == 6 && std::isfinite(r[0] + r[1] + r[2]); ++a) {
      if (r[a] < real(k.domain_min[a])) face = 2 * a;
      if (!(r[a] < real(k.domain_max[a]))) face = 2 * a + 1;
    }
    ++count[face];
  }
  static const char* names[7] = {
      "x min", "x max", "y min", "y max", "z min", "z max", "non-finite position"};
  long total = 0;
  std::string faces;
  for (int f = 0; f < 7; ++f) {
    if (count[f] == 0) continue;
    faces += (faces.empty() ? "" : ", ") + std::string(names[f]) + " " + std::to_string(count[f]);
    total += count[f];
  }
  return std::to_string(total) + " particles left the domain" +
         (faces.empty() ? "" : " (" + faces + ")");
}

struct RunState {
  double next_output;
  int snapshots;
};

CheckpointState make_checkpoint_state(const Solver& s, const Case& c, const RunState& r) {
  CheckpointState st;
  st.step = s.step_count();
  st.time = s.time();
  st.dt = s.dt();
  st.next_output_time = r.next_output;
  st.snapshot_index = r.snapshots;
  st.n0_density = s.constants().n0_density;
  st.n0_gradient = s.constants().n0_gradient;
  st.n0_laplacian = s.constants().n0_laplacian;
  st.lambda0 = s.constants().lambda0;
  st.case_text = c.text;
  st.case_path = c.source_path;
  return st;
}

std::string local_time() {
  const std::time_t now = std::time(nullptr);
  char text[64];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S %z", std::localtime(&now));
  return text;
}

std::string device_text(Backend backend) {
  if (backend == Backend::kCuda) return cuda_device_description();
  return "cpu, " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads";
}

// Ranks of this node beyond its GPUs share them (the CUDA backend takes them round
// robin). Their kernels run side by side only under the CUDA MPS daemon; without it the
// GPU is time-shared, 2.6-3.9x slower a step at 2 and 4 ranks on an H100, and the split
// stages' overlap would make it 1.4-1.6x slower still (halo_path_for; docs/scaling.md).
std::string gpu_sharing_text(Backend backend) {
  const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE");
  const int devices = backend == Backend::kCuda ? cuda_device_count() : 0;
  if (local == nullptr || devices == 0 || std::atoi(local) <= devices) return "";
  return "gpus      " + std::string(local) + " ranks on this node share its " +
         std::to_string(devices) +
         " GPU(s); their kernels run side by side only under the CUDA MPS daemon "
         "(nvidia-cuda-mps-control -d before mpirun); without it the halo's values go "
         "after whole stages unless the case names parallel.halo (docs/scaling.md)\n";
}

int omp_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

// How the steps are launched, and why from the host where they are.
std::string stepping_text(Backend backend, const Solver& s) {
  if (backend != Backend::kCuda) return "";
  const std::string why = s.host_steps_reason();
  if (why.empty())
    return "stepping  on the GPU: a CUDA graph loops over the steps from one rebuild to the "
           "next, up to 256 steps or half a second of them between host round trips (--host-steps: "
           "one launch a step)\n";
  return "stepping  one launch a step from the host (" + why + ")\n";
}

std::string options_text(const RunOptions& opt, const fs::path& out) {
  std::ostringstream o;
  o << "output    " << out.string() << "\n";
  if (!opt.restart.empty()) o << "restart   " << opt.restart << "\n";
  if (opt.max_steps >= 0) o << "steps     at most " << opt.max_steps << "\n";
  if (opt.checkpoint_every_steps > 0)
    o << "checkpt   every " << opt.checkpoint_every_steps << " steps\n";
  if (opt.checkpoint_every_minutes > 0)
    o << "checkpt   every " << opt.checkpoint_every_minutes << " minutes\n";
  return o.str();
}

// Written when the run starts (a killed run keeps it); a restart appends a section.
void write_log_head(const fs::path& out, bool append, const std::string& text, const Case& c) {
  std::ofstream log(out / "run.log", append ? std::ios::app : std::ios::trunc);
  log << (append ? "\n=== restart ===\n" : "") << "mpsflow " << version() << " (commit "
      << git_commit() << "), started " << local_time() << "\n"
      << text << "\ncase text:\n"
      << c.text << (c.text.empty() || c.text.back() == '\n' ? "" : "\n") << "\n";
}

// How a run ended, for run.log; stage seconds are the slowest rank's.
// Wall-clock seconds of each step (the host waits for the GPU at every launch's end, so
// this is what a step costs, rebuilds included; the steps of one launch share its time
// equally), and of the output.
struct StepTimes {
  std::vector<float> step_seconds;
  double output_seconds = 0;
  long rebuilds = 0;
  double to_last_output = 0;  // [s] from the start of run_case to the last output on disk

  // "mean 0.370 ms, median 0.310, p10-p90 0.290-0.520 ms over 20019 steps".
  std::string describe() const {
    if (step_seconds.empty()) return "no steps";
    std::vector<float> t = step_seconds;
    std::sort(t.begin(), t.end());
    double sum = 0;
    for (float x : t) sum += x;
    auto at = [&](double q) { return 1e3 * t[std::size_t(q * double(t.size() - 1))]; };
    char text[200];
    std::snprintf(text, sizeof text,
                  "mean %.4g ms, median %.4g, p10-p90 %.4g-%.4g ms over %zu steps",
                  1e3 * sum / double(t.size()), at(0.5), at(0.1), at(0.9), t.size());
    return text;
  }
};

struct RunResult {
  std::string probes;  // the last probe values
  long steps = 0, now_at = 0;
  double time = 0, wall = 0, exchange = 0, exchange_bytes = 0;
  double inputs = 0, setup = 0;  // [s] from the start: the case and particles read, the solver made
  double solver = 0;  // [s] making the solver (on the GPU: its context, memory and upload)
  StepTimes times;
  std::string outcome, exits;
  std::array<double, kNumStages> stage_seconds{};
  bool stages_timed = true;  // false: a GPU run without --profile-stages
  std::vector<std::string> rebalances;
};

void write_log_result(const fs::path& out, const RunResult& r, int ranks) {
  std::ofstream log(out / "run.log", std::ios::app);
  log << "outcome   " << r.outcome << "\nsteps     " << r.steps << " (now at step " << r.now_at
      << ")\ntime      " << r.time << " s\nsetup     " << r.setup << " s (" << r.inputs
      << " s to read the case and make or read its particles, " << r.solver
      << " s to start the solver)\nwall      " << r.wall << " s, "
      << double(r.steps) / std::max(r.wall, 1e-9) << " steps/s\ndomain    " << r.exits
      << "\nstep      " << r.times.describe() << " (wall clock, rank 0; output excluded)"
      << "\nrebuilds  " << r.times.rebuilds << " sorts by bucket with neighbour rebuilds ("
      << double(r.steps) / double(std::max(1L, r.times.rebuilds)) << " steps each)"
      << "\noutput    " << r.times.output_seconds << " s for snapshots and checkpoints"
      << "\nsolution  " << r.times.to_last_output
      << " s from the start to the last output on disk\n";
  if (!r.probes.empty()) log << "probes    at the end: " << r.probes << " (probes.csv)\n";
  if (ranks > 1) {
    const double steps = double(std::max(1L, r.steps));
    log << "halo      " << r.exchange / steps * 1e3
        << " ms/step in the halo exchange (slowest rank), " << r.wall / steps * 1e3
        << " ms/step in all; " << r.exchange_bytes / steps / 1e3
        << " kB/step sent (the most of a rank: refreshes, rebuilds, migration)\n\nrebalances:\n";
    for (const std::string& line : r.rebalances) log << "  " << line << "\n";
  }
  if (!r.stages_timed) {
    log << "\nseconds per stage: not timed on the GPU (run with --profile-stages)\n";
    return;
  }
  log << "\nseconds per stage" << (ranks > 1 ? " (slowest rank)" : "") << ":\n";
  double total = 0;
  for (double t : r.stage_seconds) total += t;
  for (int k = 0; k < kNumStages; ++k) {
    const double t = r.stage_seconds[k];
    char line[128];
    std::snprintf(line, sizeof line, "  %-13s %10.3f  %5.1f %%\n", stage_name(k), t,
                  100 * t / std::max(total, 1e-30));
    log << line;
  }
}

// Writes output on a background thread, one job at a time, so that the solver steps on
// while HDF5 writes the last snapshot or checkpoint, or the probes sample the last copy
// (rank 0). A failed job is reported by the next wait().
class BackgroundWriter {
 public:
  BackgroundWriter() = default;
  ~BackgroundWriter() { wait(); }
  BackgroundWriter(const BackgroundWriter&) = delete;
  BackgroundWriter& operator=(const BackgroundWriter&) = delete;

  // Waits for the write in flight; its error, "" when it succeeded or there was none.
  std::string wait() { return job_.valid() ? job_.get() : std::string(); }
  // Calls write with the copy on the writer's thread, which waits for the copy (a GPU's
  // arrives while the solver steps on); done runs there once the file is on disk.
  void write(std::shared_ptr<ParticleCopy> p, std::function<void(const ParticleSet&)> write,
             std::function<void()> done = {}) {
    job_ = std::async(std::launch::async,
                      [p = std::move(p), write = std::move(write), done = std::move(done)] {
                        try {
                          write(*p->get());
                        } catch (const std::exception& e) {
                          return std::string(e.what());
                        }
                        if (done) done();
                        return std::string();
                      });
  }

 private:
  std::future<std::string> job_;
};

int fail(const std::string& message) {
  std::cerr << "mpsflow: error: " << message << "\n";
  return 2;
}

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
bool agree(World& w, const std::string& error) {
  const int first = w.first_failing(!error.empty());
  if (first < 0) return true;
  if (w.rank() == first) fail(error);
  return false;
}

// The stepping loop with its output schedule, checkpoints, fault check and signals,
// the same on one rank and on many: every output is gathered to rank 0, which writes,
// or with a share (parallel HDF5) every rank writes its own particles of the snapshots
// and checkpoints; probes and fault reports are gathered either way.
class Run {
 public:
  Run(const RunOptions& opt, const Case& c, Solver& s, Partition& part, World& w,
      const fs::path& out, RunState rs, Clock::time_point start,
      std::shared_ptr<const FileShare> share)
      : start_(start),
        opt_(opt),
        c_(c),
        s_(s),
        part_(part),
        w_(w),
        out_(out),
        rs_(rs),
        share_(std::move(share)),
        progress_(opt.quiet || !w.root(), c.run.end_time, opt.max_steps, w.size() == 1) {
    if (!writes()) return;
    writer_ =
        std::make_unique<SnapshotWriter>(out.string(), c.physics.dim, rs.snapshots, share_.get());
    checkpoints_ = std::make_unique<CheckpointKeeper>(out, share_.get());
    if (!w_.root()) return;
    if (!share_) background_ = std::make_unique<BackgroundWriter>();
    if (!c.run.probes.empty()) {
      probes_ = std::make_unique<ProbeRecorder>((out / "probes.csv").string(), c.run.probes,
                                                c.physics, !opt.restart.empty());
      probe_worker_ = std::make_unique<BackgroundWriter>();
    }
  }

  // Returns the exit code; outcome() describes how the run ended. good: the state a
  // fault falls back to until the first snapshot (the restart's checkpoint).
  int run(bool fresh, const ParticleSet& good) {
    int code = 0;
    const double interval = c_.run.probe_interval;
    next_probe_ = fresh ? 0.0 : (std::floor(s_.time() / interval + 1e-9) + 1) * interval;
    if (fresh) {
      code = snapshot();
      rs_.next_output = c_.run.output_interval;
      remember_good(last_output_);
    } else {
      remember_good(ready_copy(good));
    }
    if (code == 0) sample_probes(1e-9 * c_.run.end_time);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    long last_snapshot_step = s_.step_count();
    const double eps = 1e-9 * c_.run.end_time;
    while (code == 0 && s_.time() < c_.run.end_time - eps &&
           (opt_.max_steps < 0 || s_.step_count() < opt_.max_steps)) {
      const std::string change = part_.between_steps(s_);
      if (!change.empty()) rebalanced(change);
      const auto start = Clock::now();
      const long steps = s_.advance(steps_until(eps), step_budget(), c_.physics.sound_speed);
      // Steps launched together share their wall time equally.
      const float each = float(seconds_since(start) / double(std::max(1L, steps)));
      times_.step_seconds.insert(times_.step_seconds.end(), std::size_t(steps), each);
      code = check_fault();
      if (code != 0) break;
      if (s_.time() >= rs_.next_output - eps) {
        code = snapshot();
        last_snapshot_step = s_.step_count();
        while (rs_.next_output <= s_.time() + eps) rs_.next_output += c_.run.output_interval;
        remember_good(last_output_);
      }
      if (code == 0) sample_probes(eps);
      if (code == 0) code = checkpoint_and_signals();
      progress_.maybe_print(s_, false);
    }
    progress_.maybe_print(s_, true);
    progress_.finish();
    if (code == 0 && last_snapshot_step != s_.step_count()) code = snapshot();
    return finish_output(code);
  }
  const std::string& outcome() const { return outcome_; }
  std::string probe_values() const { return probes_ ? probes_->last_values() : ""; }
  int snapshots() const { return rs_.snapshots; }
  StepTimes& times() { return times_; }
  const std::vector<std::string>& rebalances() const { return rebalances_; }

 private:
  // Adds the time from construction to destruction to the output's, and notes when the
  // last output was on disk.
  class OutputTimer {
   public:
    explicit OutputTimer(Run& run) : run_(run), t0_(Clock::now()) {}
    ~OutputTimer() { run_.times_.output_seconds += seconds_since(t0_); }
    OutputTimer(const OutputTimer&) = delete;
    OutputTimer& operator=(const OutputTimer&) = delete;

   private:
    Run& run_;
    Clock::time_point t0_;
  };

  // The next launch's steps go on while the time is below the next output, probe and
  // the end (less eps, as the loop above checks them) ...
  double steps_until(double eps) const {
    double until = std::min(c_.run.end_time, rs_.next_output) - eps;
    if (!c_.run.probes.empty()) until = std::min(until, next_probe_ - eps);
    return until;
  }
  // ... and stop at --steps, at the next checkpoint by steps, and after kStepsPerLaunch or
  // about kSecondsPerLaunch at the last steps' pace (signals and the checkpoint clock are
  // checked between launches: a 400M-particle step takes over a second). One step a call
  // where the steps run from the host (the decomposition rebalances between steps).
  static constexpr long kStepsPerLaunch = 256;
  static constexpr double kSecondsPerLaunch = 0.5;
  long step_budget() const {
    if (!s_.steps_on_gpu()) return 1;
    long budget = kStepsPerLaunch;
    if (!times_.step_seconds.empty()) {
      const double pace = std::max(1e-7, double(times_.step_seconds.back()));
      budget = std::clamp(long(kSecondsPerLaunch / pace), 1L, kStepsPerLaunch);
    }
    if (opt_.max_steps >= 0) budget = std::min(budget, opt_.max_steps - s_.step_count());
    if (const long every = opt_.checkpoint_every_steps; every > 0)
      budget = std::min(budget, every - s_.step_count() % every);
    return budget;
  }
  // Whether this rank writes snapshots and checkpoints: rank 0, or every rank with a share.
  bool writes() const { return w_.root() || share_ != nullptr; }
  // Collective: the snapshot of this step; 0, or 2 on every rank when it (or, gathered,
  // the previous one) could not be written.
  int snapshot() {
    const OutputTimer timer(*this);
    const std::string error = share_ ? write_shared_snapshot() : queue_gathered_snapshot();
    if (!agree(w_, error)) {
      outcome_ = "error: " + error;
      return 2;
    }
    ++rs_.snapshots;
    return 0;
  }
  // Gathered: queues the snapshot on rank 0's writer thread; the previous one's error.
  // The previous file is waited for first, so that its host copy is free for this one.
  std::string queue_gathered_snapshot() {
    const std::string error = w_.root() ? background_->wait() : "";
    last_output_ = step_copy();
    if (!w_.root()) return "";
    const SnapshotInfo info{s_.time(), s_.step_count(), s_.dt()};
    if (error.empty())
      background_->write(
          last_output_, [this, info](const ParticleSet& p) { writer_->write(p, info); },
          [this] { times_.to_last_output = seconds_since(start_); });
    return error;
  }
  // Shared: every rank writes its particles now, on this thread (MPI_THREAD_FUNNELED:
  // the MPI-IO calls of parallel HDF5 may not run on a writer thread).
  std::string write_shared_snapshot() {
    last_output_ = ready_copy(owned());
    const std::string error = attempt([&] {
      writer_->write(*last_output_->get(), {s_.time(), s_.step_count(), s_.dt()});
    });
    if (error.empty()) times_.to_last_output = seconds_since(start_);
    return error;
  }
  // Collective: this rank's particles at the current step, with fresh output fields,
  // made once per step however many outputs read them.
  const ParticleSet& owned() {
    if (owned_step_ != s_.step_count()) {
      owned_ = &part_.owned_output(s_);
      owned_step_ = s_.step_count();
    }
    return *owned_;
  }
  // Collective: every particle on rank 0 at the current step, gathered once per step
  // however many outputs (snapshot, probes, checkpoint, fault) read it.
  const ParticleSet& gathered() {
    if (gathered_step_ != s_.step_count()) {
      gathered_ = &part_.gather(owned());
      gathered_step_ = s_.step_count();
    }
    return *gathered_;
  }
  // Collective: gathered() as a copy, taken once per step however many outputs read it
  // (a GPU's arrives while the solver steps on).
  std::shared_ptr<ParticleCopy> step_copy() {
    if (copy_step_ != s_.step_count()) {
      copy_ = gathered_step_ == s_.step_count() ? ready_copy(*gathered_) : part_.output_copy(s_);
      copy_step_ = s_.step_count();
    }
    return copy_;
  }
  // Collective, when the probes are due: rank 0 samples them on every particle, on the
  // probe thread (one sample at a time; an error comes back with the next one).
  void sample_probes(double eps) {
    if (c_.run.probes.empty() || s_.time() < next_probe_ - eps) return;
    if (probes_) {
      const std::string error = probe_worker_->wait();
      if (!error.empty()) throw IoError(error);
    }
    const std::shared_ptr<ParticleCopy> all = step_copy();
    if (probes_) {
      const double t = s_.time();
      probe_worker_->write(all, [this, t](const ParticleSet& p) { probes_->sample(t, p); });
    }
    while (next_probe_ <= s_.time() + eps) next_probe_ += c_.run.probe_interval;
  }
  // Collective: waits for the last snapshot on disk and the last probe sample; 2 on
  // every rank when either failed.
  int finish_output(int code) {
    std::string error = background_ ? background_->wait() : "";
    const std::string probe_error = probe_worker_ ? probe_worker_->wait() : "";
    if (error.empty()) error = probe_error;
    if (!agree(w_, error) && code == 0) {
      outcome_ = "error: " + error;
      return 2;
    }
    return code;
  }
  // The state of the last snapshot or checkpoint, written as last_good.h5 on a fault
  // (this rank's part of it with a share).
  void remember_good(std::shared_ptr<ParticleCopy> all) {
    if (!writes() || all == nullptr) return;
    good_particles_ = std::move(all);
    good_state_ = make_checkpoint_state(s_, c_, rs_);
  }
  // Collective. A checkpoint is a rebuild point: the next step sorts and rebuilds its
  // lists on every backend, as a restart from this file does, so both continue alike.
  // Gathered, it is queued on rank 0's writer thread as a snapshot is (its error, or the
  // previous file's, comes back from the next wait); shared, every rank writes it now.
  int checkpoint() {
    const OutputTimer timer(*this);
    CheckpointState state = make_checkpoint_state(s_, c_, rs_);
    // One process's particles are the file's, in the solver's order: an engine that sorts
    // when due keeps its last sort's buckets through the file; elsewhere a checkpoint is
    // a rebuild point (below), so that a restart continues bit for bit either way.
    if (w_.size() == 1 && !share_) state.last_sort_positions = s_.last_sort_positions();
    std::string error;
    std::shared_ptr<ParticleCopy> copy;
    if (share_) {
      error = attempt([&] { checkpoints_->write(owned(), state); });
      copy = ready_copy(owned());
    } else {
      error = w_.root() ? background_->wait() : "";
      copy = step_copy();
      if (w_.root() && error.empty())
        background_->write(copy,
                           [this, state](const ParticleSet& p) { checkpoints_->write(p, state); });
    }
    if (!agree(w_, error)) {
      outcome_ = "error: " + error;
      return 2;
    }
    if (writes()) remember_good(copy);
    if (state.last_sort_positions.empty()) s_.request_rebuild();
    last_checkpoint_ = Clock::now();
    checkpoint_step_ = s_.step_count();
    return 0;
  }
  // Checkpoints every N steps (all ranks count alike), every N minutes (rank 0's clock)
  // and on a signal (any rank's): the ranks agree on the last two in one reduction.
  int checkpoint_and_signals() {
    const bool by_steps =
        opt_.checkpoint_every_steps > 0 && s_.step_count() % opt_.checkpoint_every_steps == 0;
    const bool by_clock = w_.root() && opt_.checkpoint_every_minutes > 0 &&
                          seconds_since(last_checkpoint_) >= 60 * opt_.checkpoint_every_minutes;
    std::vector<double> flags = {by_clock ? 1.0 : 0.0, double(g_signal.load())};
    w_.max(flags);
    const int sig = int(flags[1]);
    if (by_steps || flags[0] > 0 || (sig != 0 && checkpoint_step_ != s_.step_count()))
      if (const int code = checkpoint(); code != 0) return code;
    if (sig == 0) return 0;
    outcome_ = "interrupted by signal " + std::to_string(sig) + ", checkpoint written at step " +
               std::to_string(s_.step_count());
    if (w_.root()) std::cerr << "\nmpsflow: " << outcome_ << "; continue with --restart\n";
    return 128 + sig;
  }
  // The speed is global, so every rank sees a fault at the same step.
  int check_fault() {
    const double speed = s_.last_max_speed();
    if (std::isfinite(speed) && speed <= c_.physics.sound_speed) return 0;
    const ParticleSet& now = gathered();
    const std::string why = describe_fault(now, s_, speed);
    outcome_ = "fault: " + why;
    if (!writes()) return 3;
    const fs::path path = out_ / "last_good.h5";
    write_checkpoint(path.string(), *good_particles_->get(), good_state_, share_.get());
    if (!w_.root()) return 3;
    std::cerr << "\nmpsflow: error: " << why << "\nlast good state (step " << good_state_.step
              << ", t = " << good_state_.time << " s) written to " << path.string()
              << "; continue with: mpsflow run --restart " << path.string() << " --set ...\n";
    return 3;
  }
  void rebalanced(const std::string& line) {
    rebalances_.push_back(line);
    if (w_.root() && !opt_.quiet) std::cout << "rebalance " << line << "\n" << std::flush;
  }

  Clock::time_point start_;  // of run_case
  StepTimes times_;
  const RunOptions& opt_;
  const Case& c_;
  Solver& s_;
  Partition& part_;
  World& w_;
  fs::path out_;
  RunState rs_;
  std::shared_ptr<const FileShare> share_;         // nullptr: gathered to rank 0
  std::unique_ptr<SnapshotWriter> writer_;         // writes()
  std::unique_ptr<CheckpointKeeper> checkpoints_;  // writes()
  Progress progress_;
  Clock::time_point last_checkpoint_ = Clock::now();
  long checkpoint_step_ = -1;
  std::unique_ptr<BackgroundWriter> background_;    // rank 0, gathered
  std::unique_ptr<ProbeRecorder> probes_;           // rank 0
  std::unique_ptr<BackgroundWriter> probe_worker_;  // rank 0, with probes_ (goes first)
  const ParticleSet* owned_ = nullptr;              // owned() at owned_step_
  long owned_step_ = -1;
  const ParticleSet* gathered_ = nullptr;  // gathered() at gathered_step_
  long gathered_step_ = -1;
  std::shared_ptr<ParticleCopy> copy_;  // step_copy() at copy_step_
  long copy_step_ = -1;
  double next_probe_ = 0;
  std::shared_ptr<ParticleCopy> last_output_;     // what the last snapshot wrote
  std::shared_ptr<ParticleCopy> good_particles_;  // writes()
  CheckpointState good_state_;
  std::string outcome_ = "finished";
  std::vector<std::string> rebalances_;
};

// Refuses to mix two runs in one folder; --overwrite clears the earlier run's files.
std::string prepare_output(const RunOptions& opt, const fs::path& out) {
  const bool continues = continues_folder(opt, out);
  try {
    if (!continues && has_run_output(out) && !opt.overwrite)
      return "output folder '" + out.string() +
             "' already holds a run; pass --overwrite to replace it, or --out DIR";
    fs::create_directories(out);
    if (!continues && opt.overwrite) clear_run_output(out);
  } catch (const std::exception& e) {
    return "cannot prepare output folder '" + out.string() + "': " + e.what();
  }
  return "";
}

// parts: Partition::describe. A [parallel] key named for one rank is said to be unused.
std::string ranks_text(const World& w, const RunParams& run, const std::string& parts) {
  if (w.size() == 1) {
    std::string unused;
    if (run.decomposition_given)
      unused.append("ranks     1: parallel.decomposition = \"")
          .append(to_string(run.decomposition))
          .append("\" has no effect on one rank\n");
    if (run.halo_given)
      unused.append("ranks     1: parallel.halo = \"")
          .append(to_string(run.halo))
          .append("\" has no effect on one rank\n");
    if (run.parallel_hdf5_given)
      unused.append("ranks     1: output.parallel_hdf5 = ")
          .append(run.parallel_hdf5 ? "true" : "false")
          .append(" has no effect on one rank\n");
    return unused;
  }
  return "ranks     " + std::to_string(w.size()) + " x " + std::to_string(omp_threads()) +
         " threads\nparts     " + parts + "\n";
}

// Which path the snapshots and checkpoints of several ranks take.
std::string output_path_text(const World& w, bool shared) {
  if (w.size() == 1) return "";
  if (shared)
    return "snapshots parallel HDF5, " + std::to_string(w.size()) +
           " ranks (each writes its own particles into one file, collective MPI-IO)\n";
  return std::string("snapshots gathered to rank 0 (") +
         (kHaveParallelHdf5 ? "output.parallel_hdf5 = false" : "this build's HDF5 is serial") +
         ")\n";
}

}  // namespace

int run_case(const RunOptions& opt) {
  World one;
  return run_case(opt, one);
}

int run_case(const RunOptions& opt, World& w) {
  const auto run_start = Clock::now();
  Inputs in;
  const Backend backend = resolve_backend(opt.backend);
  // The GPU's start-up (its context) goes on while the case and its particles are read.
  std::future<void> device_start;
  if (backend == Backend::kCuda) device_start = std::async(std::launch::async, start_cuda_device);
  if (!agree(w, attempt([&] {
               in = load_inputs(opt, backend);
               in.c.physics =
                   physics_for(backend, opt.solver, in.c.physics, long(in.particles.size()));
             })))
    return 2;
  const double inputs_seconds = seconds_since(run_start);
  const Case& c = in.c;
  const fs::path out = output_folder(opt, c);
  if (!agree(w, w.root() ? prepare_output(opt, out) : "")) return 2;

  std::unique_ptr<Partition> part;
  std::unique_ptr<Solver> solver;
  SolverStart start;
  if (in.restart) {
    start = {in.state.time, in.state.step, restart_dt(c.physics, in.state.dt), {}};
    if (w.size() == 1) start.last_sort_positions = std::move(in.state.last_sort_positions);
  }
  const ParticleTally tally(in.particles);
  // Rank 0 keeps a restart's state (a fault's fallback until the first snapshot); otherwise
  // the particles move into this rank's share instead of being copied.
  const bool keeps_particles = in.restart && w.root();
  const auto solver_start = Clock::now();
  if (!agree(w, attempt([&] {
               if (device_start.valid()) device_start.get();
               part = w.partition(c.physics, c.run, in.particles);
               ParticleSet all = keeps_particles ? in.particles : std::move(in.particles);
               solver = make_solver(backend, c.physics, part->local_particles(std::move(all)),
                                    opt.solver, start);
             })))
    return 2;
  const double solver_seconds = seconds_since(solver_start);
  Solver& s = *solver;
  part->attach(s);
  std::shared_ptr<const FileShare> share;
  if (!agree(w, attempt([&] {
               if (c.run.parallel_hdf5) share = w.file_share();
             })))
    return 2;
  const std::string head = run_summary(c, tally, s) + ranks_text(w, c.run, part->describe(s)) +
                           output_path_text(w, share != nullptr) + "backend   " + s.backend_name() +
                           "\n" + stepping_text(backend, s) + gpu_sharing_text(backend);
  if (w.root()) {
    if (!opt.quiet) std::cout << head << std::flush;
    write_log_head(out, in.restart,
                   head + "device    " + device_text(backend) + "\n" + options_text(opt, out), c);
  }
  const RunState rs =
      in.restart ? RunState{in.state.next_output_time, in.state.snapshot_index} : RunState{0.0, 0};

  RunResult r;
  r.inputs = inputs_seconds;
  r.solver = solver_seconds;
  r.setup = seconds_since(run_start);
  const long first_step = s.step_count();
  const auto t0 = Clock::now();
  int code = 0;
  int snapshots = 0;
  std::unique_ptr<Run> run;
  const std::string error = attempt([&] {
    const long rebuilds_before = s.rebuild_count();
    run = std::make_unique<Run>(opt, c, s, *part, w, out, rs, run_start, share);
    code = run->run(!in.restart, in.particles);
    r.times = std::move(run->times());
    r.times.rebuilds = s.rebuild_count() - rebuilds_before;
    r.outcome = run->outcome();
    r.probes = run->probe_values();
    r.rebalances = run->rebalances();
    snapshots = run->snapshots();
  });
  if (!error.empty()) {
    r.outcome = "error: " + error;
    code = fail(error);
  }
  r.wall = seconds_since(t0);
  // The slowest rank's stage and exchange seconds and the busiest rank's bytes, in one
  // reduction.
  std::vector<double> maxima(s.stage_seconds().begin(), s.stage_seconds().end());
  maxima.push_back(part->exchange_seconds());
  maxima.push_back(part->exchange_bytes());
  w.max(maxima);
  std::copy(maxima.begin(), maxima.begin() + kNumStages, r.stage_seconds.begin());
  r.exchange = maxima[kNumStages];
  r.exchange_bytes = maxima[kNumStages + 1];
  r.stages_timed = backend != Backend::kCuda || opt.solver.profile_stages;
  ParticleSet final_state;
  const std::string gathered = attempt([&] { final_state = part->gather_output(s); });
  if (!w.root()) return code;
  r.steps = s.step_count() - first_step;
  r.now_at = s.step_count();
  r.time = s.time();
  r.exits = domain_exits(final_state, c.physics);
  if (!opt.quiet && error.empty())
    std::cout << "done: " << s.step_count() << " steps, t = " << s.time() << " s, " << snapshots
              << " snapshots in " << out.string() << ", " << r.exits << ", " << r.wall
              << " s wall\n";
  write_log_result(out, r, w.size());
  return code;
}

namespace {

std::string shifting_summary(const PhysicsParams& p) {
  if (p.shifting == Shifting::kNone) return "";
  std::ostringstream o;
  o << ", shifting " << to_string(p.shifting) << " (coefficient " << p.shifting_coefficient
    << ", limit " << p.shifting_limit << " l0)";
  return o.str();
}

}  // namespace

std::string run_summary(const Case& c, const ParticleTally& p, const Solver& s) {
  const StageConstants& k = s.constants();
  std::ostringstream o;
  o << "case      " << c.name << " (" << c.source_path << "), " << c.physics.dim << "D, scheme "
    << to_string(c.physics.scheme) << ", pressure gradient " << to_string(c.physics.gradient_form)
    << (c.physics.gradient_correction == GradientCorrection::kMatrix ? " (matrix-corrected)" : "")
    << (c.physics.collision ? ", collision" : "") << ", wall pressure "
    << to_string(c.physics.wall_pressure) << shifting_summary(c.physics) << "\n"
    << "particles " << p.all << ": " << p.fluid << " fluid, " << p.wall << " wall, " << p.dummy
    << " dummy\n"
    << "buckets   " << s.grid().describe() << " (skin " << c.physics.bucket_skin
    << (c.physics.bucket_skin_given ? "" : ", the engine's default") << ")\n"
    << "radii     density " << k.re_density << " m, gradient " << k.re_gradient << " m, laplacian "
    << k.re_laplacian << " m\n"
    << "n0        density " << k.n0_density << ", gradient " << k.n0_gradient << ", laplacian "
    << k.n0_laplacian << "; lambda0 " << k.lambda0 << " m^2\n"
    << "c         " << k.c << " m/s, dt " << s.dt() << " s ("
    << (c.physics.dt_fixed > 0 ? "fixed" : "adaptive") << ")\n";
  if (!c.run.probes.empty()) {
    o << "probes    " << c.run.probes.size() << " every " << c.run.probe_interval
      << " s into probes.csv:";
    for (const ProbeSpec& probe : c.run.probes) o << " " << probe_column(probe);
    o << "\n";
  }
  return o.str();
}

}  // namespace mps

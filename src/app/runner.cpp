#include "app/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "mps/bucket_grid.hpp"
#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/io.hpp"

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
         name == "particles.xmf" || name == "run.log" || name == "last_good.h5";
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

struct Inputs {
  Case c;
  bool restart = false;
  CheckpointState state;
  ParticleSet particles;
};

// The case of a fresh run, or the case and state stored in a checkpoint. --end-time
// becomes an override so that it is kept in the case text and survives a restart.
Inputs load_inputs(const RunOptions& opt) {
  Inputs in;
  std::vector<std::string> overrides = opt.overrides;
  if (opt.end_time > 0) overrides.push_back("time.end=" + exact(opt.end_time));
  if (opt.restart.empty()) {
    in.c = load_case(opt.case_path, overrides);
    return in;
  }
  in.restart = true;
  read_checkpoint(opt.restart, in.particles, in.state);
  std::string text;
  split_overrides(in.state.case_text, text, overrides);
  in.c = parse_case(text, in.state.case_path, overrides);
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
// interrupted part of the run.
class CheckpointKeeper {
 public:
  explicit CheckpointKeeper(fs::path dir) : dir_(std::move(dir)) {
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
    write_checkpoint(path.string(), p, st);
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
  std::vector<fs::path> kept_;
};

// A terminal gets one line rewritten twice a second; a pipe or file one line per 10 s.
class Progress {
 public:
  Progress(bool quiet, double end_time, long max_steps)
      : quiet_(quiet), end_(end_time), max_steps_(max_steps), tty_(isatty(2)) {}
  void maybe_print(const Solver& s, bool force) {
    if (quiet_) return;
    const double now = seconds_since(start_);
    if (!force && now - last_ < (tty_ ? 0.5 : 10.0)) return;
    const double rate = double(s.step_count() - last_step_) / std::max(1e-9, now - last_);
    char line[256];
    std::snprintf(line, sizeof line,
                  "step %8ld  t %.4f / %.4f s  dt %.3e  %.1f steps/s  %ld active  ETA %.0f s",
                  s.step_count(), s.time(), end_, s.dt(), rate, s.active_count(), eta(s, rate));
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
std::string describe_fault(Solver& s, double max_speed) {
  const ParticleSet& p = s.host_particles();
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
  log << (append ? "\n=== restart ===\n" : "") << "mpsflow " << MPS_VERSION << " (commit "
      << MPS_GIT_COMMIT << "), started " << local_time() << "\n"
      << text << "\ncase text:\n"
      << c.text << (c.text.empty() || c.text.back() == '\n' ? "" : "\n") << "\n";
}

void write_log_result(const fs::path& out, Solver& s, long first_step, double wall,
                      const std::string& outcome, const std::string& exits) {
  std::ofstream log(out / "run.log", std::ios::app);
  const long steps = s.step_count() - first_step;
  log << "outcome   " << outcome << "\nsteps     " << steps << " (now at step " << s.step_count()
      << ")\ntime      " << s.time() << " s\nwall      " << wall << " s, "
      << double(steps) / std::max(wall, 1e-9) << " steps/s\ndomain    " << exits
      << "\n\nseconds per stage:\n";
  double total = 0;
  for (double t : s.stage_seconds()) total += t;
  for (int k = 0; k < kNumStages; ++k) {
    const double t = s.stage_seconds()[k];
    char line[128];
    std::snprintf(line, sizeof line, "  %-13s %10.3f  %5.1f %%\n", stage_name(k), t,
                  100 * t / std::max(total, 1e-30));
    log << line;
  }
}

int fail(const std::string& message) {
  std::cerr << "mpsflow: error: " << message << "\n";
  return 2;
}

// The stepping loop with its output schedule, checkpoints, fault check and signals.
class Run {
 public:
  Run(const RunOptions& opt, const Case& c, Solver& s, const fs::path& out, RunState rs)
      : opt_(opt),
        c_(c),
        s_(s),
        out_(out),
        rs_(rs),
        writer_(out.string(), c.physics.dim, rs.snapshots),
        checkpoints_(out),
        progress_(opt.quiet, c.run.end_time, opt.max_steps) {}

  // Returns the exit code; outcome() describes how the run ended.
  int run(bool fresh) {
    if (fresh) {
      snapshot();
      rs_.next_output = c_.run.output_interval;
    }
    remember_good();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    long last_snapshot_step = s_.step_count();
    const double eps = 1e-9 * c_.run.end_time;
    int code = 0;
    while (code == 0 && s_.time() < c_.run.end_time - eps &&
           (opt_.max_steps < 0 || s_.step_count() < opt_.max_steps)) {
      s_.step();
      code = check_fault();
      if (code != 0) break;
      if (s_.time() >= rs_.next_output - eps) {
        snapshot();
        last_snapshot_step = s_.step_count();
        while (rs_.next_output <= s_.time() + eps) rs_.next_output += c_.run.output_interval;
        remember_good();
      }
      maybe_checkpoint();
      code = check_signal();
      progress_.maybe_print(s_, false);
    }
    progress_.maybe_print(s_, true);
    progress_.finish();
    if (code == 0 && last_snapshot_step != s_.step_count()) snapshot();
    return code;
  }
  const std::string& outcome() const { return outcome_; }
  int snapshots() const { return rs_.snapshots; }

 private:
  void snapshot() {
    s_.update_output_fields();
    writer_.write(s_.host_particles(), {s_.time(), s_.step_count(), s_.dt()});
    rs_.snapshots = writer_.count();
  }
  // The state of the last snapshot or checkpoint, written as last_good.h5 on a fault.
  void remember_good() {
    good_particles_ = s_.host_particles();
    good_state_ = make_checkpoint_state(s_, c_, rs_);
  }
  void checkpoint() {
    checkpoints_.write(s_.host_particles(), make_checkpoint_state(s_, c_, rs_));
    remember_good();
    last_checkpoint_ = Clock::now();
    checkpoint_step_ = s_.step_count();
  }
  void maybe_checkpoint() {
    const bool by_steps =
        opt_.checkpoint_every_steps > 0 && s_.step_count() % opt_.checkpoint_every_steps == 0;
    const bool by_clock = opt_.checkpoint_every_minutes > 0 &&
                          seconds_since(last_checkpoint_) >= 60 * opt_.checkpoint_every_minutes;
    if (by_steps || by_clock) checkpoint();
  }
  int check_fault() {
    const double speed = s_.last_max_speed();
    if (std::isfinite(speed) && speed <= c_.physics.sound_speed) return 0;
    const std::string why = describe_fault(s_, speed);
    const fs::path path = out_ / "last_good.h5";
    write_checkpoint(path.string(), good_particles_, good_state_);
    outcome_ = "fault: " + why;
    std::cerr << "\nmpsflow: error: " << why << "\nlast good state (step " << good_state_.step
              << ", t = " << good_state_.time << " s) written to " << path.string()
              << "; continue with: mpsflow run --restart " << path.string() << " --set ...\n";
    return 3;
  }
  int check_signal() {
    const int sig = g_signal;
    if (sig == 0) return 0;
    if (checkpoint_step_ != s_.step_count()) checkpoint();
    outcome_ = "interrupted by signal " + std::to_string(sig) + ", checkpoint written at step " +
               std::to_string(s_.step_count());
    std::cerr << "\nmpsflow: " << outcome_ << "; continue with --restart\n";
    return 128 + sig;
  }

  const RunOptions& opt_;
  const Case& c_;
  Solver& s_;
  fs::path out_;
  RunState rs_;
  SnapshotWriter writer_;
  CheckpointKeeper checkpoints_;
  Progress progress_;
  Clock::time_point last_checkpoint_ = Clock::now();
  long checkpoint_step_ = -1;
  ParticleSet good_particles_;
  CheckpointState good_state_;
  std::string outcome_ = "finished";
};

// Refuses to mix two runs in one folder; --overwrite clears the earlier run's files.
int prepare_output(const RunOptions& opt, const fs::path& out) {
  const bool continues = continues_folder(opt, out);
  try {
    if (!continues && has_run_output(out) && !opt.overwrite)
      return fail("output folder '" + out.string() +
                  "' already holds a run; pass --overwrite to replace it, or --out DIR");
    fs::create_directories(out);
    if (!continues && opt.overwrite) clear_run_output(out);
  } catch (const std::exception& e) {
    return fail("cannot prepare output folder '" + out.string() + "': " + e.what());
  }
  return 0;
}

}  // namespace

int run_case(const RunOptions& opt) {
  Inputs in;
  std::unique_ptr<Solver> solver;
  const Backend backend = resolve_backend(opt.backend);
  try {
    in = load_inputs(opt);
    if (in.restart)
      solver = make_solver(backend, in.c.physics, std::move(in.particles), opt.solver,
                           {in.state.time, in.state.step, restart_dt(in.c.physics, in.state.dt)});
    else
      solver = make_solver(backend, in.c, opt.solver);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  const Case& c = in.c;
  const fs::path out = output_folder(opt, c);
  if (const int code = prepare_output(opt, out); code != 0) return code;
  Solver& s = *solver;
  const std::string head = run_summary(c, s) + "backend   " + s.backend_name() + "\n";
  if (!opt.quiet) std::cout << head << std::flush;
  write_log_head(out, in.restart,
                 head + "device    " + device_text(backend) + "\n" + options_text(opt, out), c);

  const RunState rs =
      in.restart ? RunState{in.state.next_output_time, in.state.snapshot_index} : RunState{0.0, 0};
  const long first_step = s.step_count();
  const auto t0 = Clock::now();
  std::string outcome;
  int code = 0;
  try {
    Run r(opt, c, s, out, rs);
    code = r.run(!in.restart);
    outcome = r.outcome();
    if (!opt.quiet)
      std::cout << "done: " << s.step_count() << " steps, t = " << s.time() << " s, "
                << r.snapshots() << " snapshots in " << out.string() << ", "
                << domain_exits(s.host_particles(), c.physics) << ", " << seconds_since(t0)
                << " s wall\n";
  } catch (const std::exception& e) {
    outcome = std::string("error: ") + e.what();
    code = fail(e.what());
  }
  write_log_result(out, s, first_step, seconds_since(t0), outcome,
                   domain_exits(s.host_particles(), c.physics));
  return code;
}

std::string run_summary(const Case& c, const Solver& s) {
  const ParticleSet& p = c.particles;
  const StageConstants& k = s.constants();
  std::ostringstream o;
  o << "case      " << c.name << " (" << c.source_path << "), " << c.physics.dim << "D, scheme "
    << to_string(c.physics.scheme) << "\n"
    << "particles " << p.size() << ": " << p.count(kFluid) << " fluid, " << p.count(kWall)
    << " wall, " << p.count(kDummy) << " dummy\n"
    << "buckets   " << s.grid().describe() << "\n"
    << "radii     density " << k.re_density << " m, gradient " << k.re_gradient << " m, laplacian "
    << k.re_laplacian << " m\n"
    << "n0        density " << k.n0_density << ", gradient " << k.n0_gradient << ", laplacian "
    << k.n0_laplacian << "; lambda0 " << k.lambda0 << " m^2\n"
    << "c         " << k.c << " m/s, dt " << s.dt() << " s ("
    << (c.physics.dt_fixed > 0 ? "fixed" : "adaptive") << ")\n";
  return o.str();
}

}  // namespace mps

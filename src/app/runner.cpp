#include "app/runner.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/io.hpp"

namespace fs = std::filesystem;

namespace mps {
namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) {
  g_signal = sig;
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

bool has_run_output(const fs::path& dir) {
  if (!fs::exists(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("snap_", 0) == 0 || name.rfind("checkpoint_", 0) == 0 ||
        name == "particles.xmf" || name == "run.log")
      return true;
  }
  return false;
}

void clear_run_output(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("snap_", 0) == 0 || name.rfind("checkpoint_", 0) == 0 ||
        name == "particles.xmf" || name == "run.log" || name == "last_good.h5")
      fs::remove(e.path());
  }
}

std::string summary(const Case& c, const Solver& s) {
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
    << (c.physics.dt_fixed > 0 ? "fixed" : "adaptive") << ")\n"
    << "backend   " << s.backend_name() << "\n";
  return o.str();
}

// Keeps the newest two checkpoints of a run.
class CheckpointKeeper {
 public:
  explicit CheckpointKeeper(fs::path dir) : dir_(std::move(dir)) {}
  void write(const ParticleSet& p, const CheckpointState& st) {
    char name[64];
    std::snprintf(name, sizeof name, "checkpoint_%010ld.h5", st.step);
    const fs::path path = dir_ / name;
    write_checkpoint(path.string(), p, st);
    written_.push_back(path);
    while (written_.size() > 2) {
      fs::remove(written_.front());
      written_.erase(written_.begin());
    }
  }

 private:
  fs::path dir_;
  std::vector<fs::path> written_;
};

class Progress {
 public:
  Progress(bool quiet, double end_time) : quiet_(quiet), end_(end_time), tty_(isatty(2)) {}
  void maybe_print(const Solver& s, bool force) {
    if (quiet_) return;
    const double now = seconds_since(start_);
    if (!force && now - last_ < (tty_ ? 0.5 : 10.0)) return;
    const double rate = double(s.step_count() - last_step_) / std::max(1e-9, now - last_);
    const double eta = rate > 0 ? (end_ - s.time()) / (s.dt() * rate) : 0;
    char line[256];
    std::snprintf(line, sizeof line,
                  "step %8ld  t %.4f / %.4f s  dt %.3e  %.1f steps/s  ETA %.0f s", s.step_count(),
                  s.time(), end_, s.dt(), rate, std::max(0.0, eta));
    std::cerr << (tty_ ? "\r" : "") << line << (tty_ ? "" : "\n") << std::flush;
    last_ = now;
    last_step_ = s.step_count();
  }
  void finish() {
    if (!quiet_ && tty_) std::cerr << "\n";
  }

 private:
  bool quiet_;
  double end_;
  bool tty_;
  Clock::time_point start_ = Clock::now();
  double last_ = 0;
  long last_step_ = 0;
};

// A fault: non-finite or exploding speed. Names the worst particles.
std::string describe_fault(Solver& s, double max_speed) {
  const ParticleSet& p = s.host_particles();
  std::ostringstream o;
  o << "step " << s.step_count() << " (t = " << s.time() << " s): ";
  o << (std::isfinite(max_speed)
            ? "largest fluid speed " + std::to_string(max_speed) + " m/s exceeds the sound speed"
            : std::string("non-finite velocity or position"));
  int listed = 0;
  for (std::size_t i = 0; i < p.size() && listed < 5; ++i) {
    const Vec3 u = p.velocity[i];
    const double sp = std::sqrt(double(norm2(u)));
    if (p.type[i] == kFluid && (!std::isfinite(sp) || sp > 0.5 * max_speed)) {
      o << (listed ? ", " : "; particles ") << "id " << p.id[i] << " at (" << p.position[i].x
        << ", " << p.position[i].y << ", " << p.position[i].z << ") speed " << sp;
      ++listed;
    }
  }
  o << ". Likely cause: dt too large for the sound speed (lower time.acoustic or time.dt), "
       "or a sound speed too low for this flow (raise physics.sound_speed).";
  return o.str();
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

void write_log(const fs::path& out, const Case& c, Solver& s, const std::string& head, double wall,
               const std::string& outcome) {
  std::ofstream log(out / "run.log");
  log << "mpsflow " << MPS_VERSION << " (commit " << MPS_GIT_COMMIT << ")\n"
      << head << "device    "
      << (cuda_device_description().empty() ? "cpu" : cuda_device_description()) << "\n\noutcome   "
      << outcome << "\nsteps     " << s.step_count() << "\ntime      " << s.time()
      << " s\nwall      " << wall << " s\n\nseconds per stage:\n";
  for (int k = 0; k < kNumStages; ++k)
    log << "  " << stage_name(k) << " " << s.stage_seconds()[k] << "\n";
  log << "\ncase text:\n" << c.text << "\n";
}

int fail(const std::string& message) {
  std::cerr << "mpsflow: error: " << message << "\n";
  return 2;
}

}  // namespace

int run_case(const RunOptions& opt) {
  Case c;
  CheckpointState restart_state;
  ParticleSet restart_particles;
  try {
    if (!opt.restart.empty()) {
      read_checkpoint(opt.restart, restart_particles, restart_state);
      c = parse_case(restart_state.case_text, restart_state.case_path, opt.overrides);
    } else {
      c = load_case(opt.case_path, opt.overrides);
    }
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  if (opt.end_time > 0) c.run.end_time = opt.end_time;

  const fs::path out = opt.out_dir.empty() ? fs::path("out") / c.name : fs::path(opt.out_dir);
  if (opt.restart.empty() && has_run_output(out)) {
    if (!opt.overwrite)
      return fail("output folder '" + out.string() +
                  "' already holds a run; pass --overwrite to replace it, or --out DIR");
  }

  std::unique_ptr<Solver> solver;
  try {
    solver = make_solver(resolve_backend(opt.backend), c, opt.solver);
    if (!opt.restart.empty())
      solver->load_state(restart_particles, restart_state.time, restart_state.step,
                         restart_state.dt);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  Solver& s = *solver;
  const std::string head = summary(c, s);
  if (!opt.quiet) std::cout << head << std::flush;

  try {
    fs::create_directories(out);
    if (opt.restart.empty() && opt.overwrite) clear_run_output(out);
  } catch (const std::exception& e) {
    return fail("cannot prepare output folder '" + out.string() + "': " + e.what());
  }

  RunState rs{0.0, 0};
  if (!opt.restart.empty()) rs = {restart_state.next_output_time, restart_state.snapshot_index};
  const auto t0 = Clock::now();
  std::string outcome = "finished";
  int code = 0;
  try {
    SnapshotWriter writer(out.string(), c.physics.dim, rs.snapshots);
    CheckpointKeeper checkpoints(out);
    auto snapshot = [&] {
      s.update_output_fields();
      writer.write(s.host_particles(), {s.time(), s.step_count(), s.dt()});
      rs.snapshots = writer.count();
    };
    auto checkpoint = [&] {
      checkpoints.write(s.host_particles(), make_checkpoint_state(s, c, rs));
    };
    if (opt.restart.empty()) {
      snapshot();
      rs.next_output = c.run.output_interval;
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    Progress progress(opt.quiet, c.run.end_time);
    long last_snapshot_step = s.step_count();
    auto last_checkpoint = Clock::now();
    ParticleSet last_good = s.host_particles();
    const double eps = 1e-9 * c.run.end_time;
    while (s.time() < c.run.end_time - eps &&
           (opt.max_steps < 0 || s.step_count() < opt.max_steps)) {
      s.step();
      const double speed = s.last_max_speed();
      if (!std::isfinite(speed) || speed > c.physics.sound_speed) {
        const std::string why = describe_fault(s, speed);
        write_checkpoint((out / "last_good.h5").string(), last_good,
                         make_checkpoint_state(s, c, rs));
        std::cerr << "\n";
        outcome = "fault: " + why;
        code = 3;
        std::cerr << "mpsflow: error: " << why << "\nlast good state written to "
                  << (out / "last_good.h5").string() << "\n";
        break;
      }
      if (s.time() >= rs.next_output - eps) {
        snapshot();
        last_good = s.host_particles();
        last_snapshot_step = s.step_count();
        while (rs.next_output <= s.time() + eps) rs.next_output += c.run.output_interval;
      }
      const bool by_steps =
          opt.checkpoint_every_steps > 0 && s.step_count() % opt.checkpoint_every_steps == 0;
      const bool by_clock = opt.checkpoint_every_minutes > 0 &&
                            seconds_since(last_checkpoint) >= 60 * opt.checkpoint_every_minutes;
      if (by_steps || by_clock) {
        checkpoint();
        last_checkpoint = Clock::now();
      }
      if (g_signal != 0) {
        checkpoint();
        outcome = "interrupted by signal " + std::to_string(int(g_signal)) + ", checkpoint written";
        code = 130;
        break;
      }
      progress.maybe_print(s, false);
    }
    progress.maybe_print(s, true);
    progress.finish();
    if (code == 0 && last_snapshot_step != s.step_count()) snapshot();
    const ParticleSet& p = s.host_particles();
    if (!opt.quiet)
      std::cout << "done: " << s.step_count() << " steps, t = " << s.time() << " s, "
                << rs.snapshots << " snapshots in " << out.string() << ", " << p.count(kInactive)
                << " particles left the domain, " << seconds_since(t0) << " s wall\n";
  } catch (const std::exception& e) {
    outcome = std::string("error: ") + e.what();
    code = fail(e.what());
  }
  write_log(out, c, s, head, seconds_since(t0), outcome);
  return code;
}

}  // namespace mps

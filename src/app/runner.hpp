// The run driver behind `mpsflow run`, on one rank or under mpirun: case, solver,
// output schedule, progress, log, faults, checkpoints and restart.
#pragma once

#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"

namespace mps {

enum class BackendChoice { kAuto, kCpu, kCuda };

struct RunOptions {
  std::string case_path;
  std::vector<std::string> overrides;
  std::string out_dir;  // "" = out/<case name>
  BackendChoice backend = BackendChoice::kAuto;
  SolverOptions solver;
  double end_time = -1;  // < 0: the case's
  long max_steps = -1;   // < 0: no limit
  bool quiet = false;
  bool overwrite = false;
  std::string restart;  // checkpoint to continue from
  long checkpoint_every_steps = 0;
  double checkpoint_every_minutes = 0;
};

class World;

// How many particles a run has, of each type: all of the run's, counted before they move
// into the ranks' solvers.
struct ParticleTally {
  std::size_t all = 0, fluid = 0, wall = 0, dummy = 0;
  explicit ParticleTally(const ParticleSet& p)
      : all(p.size()), fluid(p.count(kFluid)), wall(p.count(kWall)), dummy(p.count(kDummy)) {}
};

// The start-up summary: particles by type, buckets, radii, n0, lambda0, c, dt.
std::string run_summary(const Case& c, const ParticleTally& particles, const Solver& s);

// Runs a case (or continues a checkpoint) to its end over the ranks of `world`, one
// rank or many alike; returns the process exit code (0 success), the same on every
// rank. Errors are printed to stderr with the file, key and reason, once.
int run_case(const RunOptions& options, World& world);
// On one rank.
int run_case(const RunOptions& options);

}  // namespace mps

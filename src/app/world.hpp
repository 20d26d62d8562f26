// The ranks a run is spread over, as the run driver sees them: who we are, agreement,
// reductions, and this rank's share of the particles. One rank: the trivial world
// below; several: Open MPI underneath (src/mpi/mpi_world.hpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/io.hpp"
#include "mps/solver.hpp"

namespace mps {

// This rank's share of a run's particles and what keeps it consistent while it steps.
class Partition {
 public:
  virtual ~Partition() = default;
  // The particles of this rank, out of all of them (every rank holds the whole set).
  virtual ParticleSet local_particles(ParticleSet all) = 0;
  // Collective: makes the solver of this rank part of the whole (hooks, a common dt).
  virtual void attach(Solver& solver) = 0;
  // Collective, between steps: what the next step needs that is not done inside it
  // (re-balancing); returns a line for the log when something changed.
  virtual std::string between_steps(Solver& solver) = 0;
  // Collective: the particles this rank owns (no halo copies), with fresh number
  // densities and pressures.
  virtual const ParticleSet& owned_output(Solver& solver) = 0;
  // Collective: every rank's owned_output on rank 0 (in the solver's order on one rank,
  // by id on several); empty on the other ranks.
  virtual const ParticleSet& gather(const ParticleSet& owned) = 0;
  const ParticleSet& gather_output(Solver& solver) { return gather(owned_output(solver)); }
  // Collective: gather_output as a copy, which one rank may deliver while it steps on.
  virtual std::shared_ptr<ParticleCopy> output_copy(Solver& solver) {
    return ready_copy(gather_output(solver));
  }
  // "x columns [0,12) 3400 ...", "boxes [0,35)x[0,14) 5210 ..." or "" on one rank.
  virtual std::string describe(Solver& solver) = 0;
  // Seconds spent exchanging data since the start, and the bytes this rank sent.
  virtual double exchange_seconds() const = 0;
  virtual double exchange_bytes() const { return 0; }
};

class World {
 public:
  virtual ~World() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  bool root() const { return rank() == 0; }
  virtual void barrier() {}
  // Collective: the lowest rank whose `failed` is true, -1 when none is.
  virtual int first_failing(bool failed) { return failed ? 0 : -1; }
  // Collective element-wise maxima and sums over the ranks.
  virtual void max(std::vector<double>& values) { (void)values; }
  virtual long sum(long value) { return value; }
  // run: how several ranks share the bucket grid and exchange their halo (one rank has
  // no use for it).
  virtual std::unique_ptr<Partition> partition(const PhysicsParams& physics, const RunParams& run,
                                               const ParticleSet& all);
  // How the ranks write one output file together where the HDF5 library can (parallel
  // HDF5, several ranks); nullptr: rank 0 writes what gather() brings it.
  virtual std::shared_ptr<const FileShare> file_share() { return nullptr; }
};

// One rank: every particle, no exchange.
class WholePartition final : public Partition {
 public:
  ParticleSet local_particles(ParticleSet all) override { return all; }
  void attach(Solver&) override {}
  std::string between_steps(Solver&) override { return ""; }
  const ParticleSet& owned_output(Solver& solver) override {
    solver.update_output_fields();
    return solver.host_particles();
  }
  const ParticleSet& gather(const ParticleSet& owned) override { return owned; }
  std::shared_ptr<ParticleCopy> output_copy(Solver& solver) override {
    solver.update_output_fields();
    return solver.copy_particles();
  }
  std::string describe(Solver&) override { return ""; }
  double exchange_seconds() const override { return 0; }
};

inline std::unique_ptr<Partition> World::partition(const PhysicsParams&, const RunParams&,
                                                   const ParticleSet&) {
  return std::make_unique<WholePartition>();
}

}  // namespace mps

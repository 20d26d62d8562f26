// Multi-rank runs: `mpirun -n N mpsflow run CASE ...` decomposes the case into slabs,
// one per rank (src/mpi/halo_exchange.hpp), and writes the same snapshots as one rank.
#pragma once

#include "app/runner.hpp"

namespace mps {

// MPI for main(): MPI_Init_thread (funneled: only the main thread calls MPI, the OpenMP
// loops never do) on construction, MPI_Finalize on destruction.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int size() const { return size_; }
  int rank() const { return rank_; }

 private:
  bool active_;
  int size_ = 1, rank_ = 0;
};

// Steps between two placements of the slabs by particle count.
constexpr long kRebalanceEvery = 100;

// Runs a case over the ranks of MPI_COMM_WORLD (collective; MPI must be initialised).
// Returns the process exit code, the same on every rank: 0 success, 2 bad case, options
// or output folder (one message, from the lowest rank that saw it), 3 a fault.
// Restart and checkpoints are not supported across ranks (exit code 2).
int run_distributed(const RunOptions& options);

}  // namespace mps

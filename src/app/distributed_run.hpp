// Multi-rank runs: `mpirun -n N mpsflow run CASE ...` runs the one run driver
// (runner.hpp) over the ranks of MPI_COMM_WORLD, each holding a slab of the particles
// (src/mpi), and writes the same files as one rank.
#pragma once

#include "app/runner.hpp"

namespace mps {

// True when a launcher (mpirun, srun) started this process.
bool started_by_mpi_launcher();

// MPI for main(): MPI_Init_thread (funneled: only the main thread calls MPI, the OpenMP
// loops never do) on construction when a launcher started us, MPI_Finalize on
// destruction.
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

// run_case over MPI_COMM_WORLD (collective; MPI must be initialised).
int run_distributed(const RunOptions& options);

}  // namespace mps

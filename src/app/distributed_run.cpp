#ifdef MPS_HAVE_MPI
#include "app/distributed_run.hpp"

#include <mpi.h>

#include <cstdlib>

#include "mpi/mpi_world.hpp"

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

int run_distributed(const RunOptions& options) {
  MpiWorld world(MPI_COMM_WORLD);
  return run_case(options, world);
}

}  // namespace mps
#endif

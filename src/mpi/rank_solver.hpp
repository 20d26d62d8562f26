// One rank's part of a decomposed case: its box's particles in a solver whose step
// hooks are a HaloExchange.
#pragma once

#include <mpi.h>

#include <memory>

#include "mpi/halo_exchange.hpp"
#include "mps/case.hpp"
#include "mps/solver.hpp"

namespace mps {

// The slabs of the particles balanced by work over `ranks` ranks.
Decomposition balanced_decomposition(const BucketGrid& grid, const ParticleSet& all, int ranks);
Decomposition balanced_decomposition(const Case& c, int ranks);
// Slabs or a bisection of the particles' work over `ranks` ranks.
Decomposition decompose(DecompositionKind kind, const BucketGrid& grid, const ParticleSet& all,
                        int ranks);
Decomposition decompose(DecompositionKind kind, const Case& c, int ranks);

// Not collective (a rank may fail alone: agree before going on). c: the whole case,
// which every rank generates; the solver holds the particles of rank's box.
std::unique_ptr<Solver> make_rank_solver(const Case& c, const Decomposition& d, int rank,
                                         Backend backend, const SolverOptions& options);

// Collective: the exchange that becomes s's step hooks (keep it alive while s steps).
// id_count: one more than the largest particle id. The first dt is made the smallest
// over the ranks, each having seen only its own particles, so that all step alike.
std::unique_ptr<HaloExchange> attach_exchange(MPI_Comm comm, std::int64_t id_count,
                                              const Decomposition& d, Solver& s,
                                              HaloPath path = HaloPath::kSlots);
std::unique_ptr<HaloExchange> attach_exchange(MPI_Comm comm, const Case& c, const Decomposition& d,
                                              Solver& s, HaloPath path = HaloPath::kSlots);

}  // namespace mps

#include "mpi/rank_solver.hpp"

namespace mps {

Decomposition balanced_decomposition(const Case& c, int ranks) {
  const BucketGrid grid(c.physics);
  return Decomposition::balanced(column_counts(c.particles, grid.geometry()), ranks);
}

std::unique_ptr<Solver> make_rank_solver(const Case& c, const Decomposition& d, int rank,
                                         Backend backend, const SolverOptions& options) {
  const BucketGrid grid(c.physics);
  Case local = c;
  local.particles = slab_particles(c.particles, d, grid.geometry(), rank);
  return make_solver(backend, local, options);
}

std::unique_ptr<HaloExchange> attach_exchange(MPI_Comm comm, const Case& c, const Decomposition& d,
                                              Solver& s) {
  auto exchange = std::make_unique<HaloExchange>(comm, d, s.grid().geometry(),
                                                 std::int64_t(c.particles.size()));
  double dt = s.dt();
  MPI_Allreduce(MPI_IN_PLACE, &dt, 1, MPI_DOUBLE, MPI_MIN, comm);
  s.set_dt(dt);
  s.set_hooks(exchange.get());
  return exchange;
}

}  // namespace mps

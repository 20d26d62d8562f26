#include "mpi/rank_solver.hpp"

#include "neighbour/bucket_grid.hpp"

namespace mps {

Decomposition balanced_decomposition(const BucketGrid& grid, const ParticleSet& all, int ranks) {
  return Decomposition::balanced(column_counts(all, grid.geometry()), ranks);
}

Decomposition balanced_decomposition(const Case& c, int ranks) {
  return balanced_decomposition(BucketGrid(c.physics), c.particles, ranks);
}

Decomposition decompose(DecompositionKind kind, const BucketGrid& grid, const ParticleSet& all,
                        int ranks) {
  return Decomposition::make(kind, all, grid.geometry(), ranks);
}

Decomposition decompose(DecompositionKind kind, const Case& c, int ranks) {
  return decompose(kind, BucketGrid(c.physics), c.particles, ranks);
}

std::unique_ptr<Solver> make_rank_solver(const Case& c, const Decomposition& d, int rank,
                                         Backend backend, const SolverOptions& options) {
  const BucketGrid grid(c.physics);
  return make_solver(backend, c.physics, slab_particles(c.particles, d, grid.geometry(), rank),
                     options, {});
}

std::unique_ptr<HaloExchange> attach_exchange(MPI_Comm comm, std::int64_t id_count,
                                              const Decomposition& d, Solver& s, HaloPath path) {
  auto exchange = std::make_unique<HaloExchange>(comm, d, s.grid().geometry(), id_count, path);
  double dt = s.dt();
  MPI_Allreduce(MPI_IN_PLACE, &dt, 1, MPI_DOUBLE, MPI_MIN, comm);
  s.set_dt(dt);
  s.set_hooks(exchange.get());
  return exchange;
}

std::unique_ptr<HaloExchange> attach_exchange(MPI_Comm comm, const Case& c, const Decomposition& d,
                                              Solver& s, HaloPath path) {
  return attach_exchange(comm, std::int64_t(c.particles.size()), d, s, path);
}

}  // namespace mps

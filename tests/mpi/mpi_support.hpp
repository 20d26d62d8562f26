// Shared by the MPI suites: the world, single-rank reference runs, decomposed runs and
// their comparison by particle id.
#pragma once

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "mpi/gather.hpp"
#include "mpi/rank_solver.hpp"

namespace mps::test {

inline int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

inline int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

// The state of a solver in id order (ids are 0..N-1).
inline ParticleSet by_id(const ParticleSet& p) {
  ParticleSet out = p;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const auto i = static_cast<std::size_t>(p.id[k]);
    out.position[i] = p.position[k];
    out.velocity[i] = p.velocity[k];
    out.pressure[i] = p.pressure[k];
    out.number_density[i] = p.number_density[k];
    out.type[i] = p.type[k];
    out.id[i] = p.id[k];
  }
  return out;
}

inline SolverOptions one_thread() {
  SolverOptions o;
  o.threads = 1;
  return o;
}

// One rank, no hooks: the reference.
inline ParticleSet run_single(const Case& c, long steps) {
  Solver s(c, one_thread());
  for (long k = 0; k < steps; ++k) s.step();
  return by_id(s.host_particles());
}

// Collective: the case decomposed over the world, re-balanced every rebalance_every
// steps; the gathered state on rank 0 (sorted by id), empty elsewhere.
inline ParticleSet run_decomposed(const Case& c, const Decomposition& d, long steps,
                                  long rebalance_every) {
  std::unique_ptr<Solver> s = make_rank_solver(c, d, world_rank(), Backend::kCpu, one_thread());
  std::unique_ptr<HaloExchange> ex = attach_exchange(MPI_COMM_WORLD, c, d, *s);
  for (long k = 0; k < steps; ++k) {
    if (k > 0 && k % rebalance_every == 0) ex->rebalance(*s);
    s->step();
  }
  return gather_particles(MPI_COMM_WORLD, ex->owned(*s));
}

struct Difference {
  double max_position = 0;  // [m]
  long type_mismatches = 0;
};

// got must hold every id once, in order (as gather_particles returns it).
inline Difference compare(const ParticleSet& got, const ParticleSet& want) {
  Difference d;
  for (std::size_t i = 0; i < want.size(); ++i) {
    const Vec3 e = got.position[i] - want.position[i];
    d.max_position = std::max(d.max_position, std::sqrt(double(norm2(e))));
    d.type_mismatches += got.type[i] != want.type[i];
  }
  return d;
}

inline void expect_ids_complete(const ParticleSet& got, std::size_t n) {
  ASSERT_EQ(got.size(), n);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(got.id[i], std::int64_t(i)) << "missing or twice";
}

}  // namespace mps::test

// The step hooks of a rank: migration of particles between slabs, a one-bucket halo
// of copies from the two neighbour ranks, its refresh before each neighbour stage, and
// the global reductions. Only non-blocking point-to-point with the neighbours per step.
#pragma once

#include <mpi.h>

#include <array>
#include <cstdint>
#include <vector>

#include "mpi/decomposition.hpp"
#include "mps/solver.hpp"

namespace mps {

class HaloExchange : public StepHooks {
 public:
  // id_count: one more than the largest particle id of the whole run (ids index arrays).
  HaloExchange(MPI_Comm comm, const Decomposition& d, const GridGeometry& g, std::int64_t id_count);
  ~HaloExchange() override;
  HaloExchange(const HaloExchange&) = delete;
  HaloExchange& operator=(const HaloExchange&) = delete;

  // kStepBegin also serves outside step(): before update_output_fields() for output.
  void at(Point point, Solver& solver) override;
  double global_max(double local) override;

  // Places the slabs anew by the particle count per bucket column (collective) and
  // migrates; drops the halo, which the next kStepBegin rebuilds. Returns the counts.
  std::vector<long> rebalance(Solver& solver);
  // Copies of the particles this rank owns (no halo copies).
  ParticleSet owned(Solver& solver);

  const Decomposition& decomposition() const { return d_; }
  // Wall-clock seconds spent in the hooks and reductions since construction.
  double seconds() const { return seconds_; }

 private:
  template <class T>
  using Pair = std::array<std::vector<T>, 2>;  // [0] left neighbour, [1] right neighbour

  void drop_halo(ParticleSet& p);
  void migrate(ParticleSet& p, int passes);
  void build_halo(ParticleSet& p);
  void resolve_slots(const ParticleSet& p);
  template <class T, class Get, class Set>
  void refresh(Solver& solver, Get get, Set set);
  template <class T>
  void swap_known(const Pair<T>& send, Pair<T>& recv) const;
  template <class T>
  Pair<T> swap(const Pair<T>& send) const;

  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0;
  std::array<int, 2> peer_{};  // MPI_PROC_NULL at the ends of the row of slabs
  Decomposition d_;
  GridGeometry g_;
  std::vector<std::uint8_t> is_halo_;  // by id
  std::vector<int> slot_;              // by id: local index after the latest sort
  Pair<std::int64_t> sent_ids_, halo_ids_;
  Pair<int> sent_slots_, halo_slots_;
  bool stale_ = true;  // slots predate the latest sort
  double seconds_ = 0;
};

}  // namespace mps

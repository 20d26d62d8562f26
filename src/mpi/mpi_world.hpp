// The world of an `mpirun` run: the ranks of a communicator, and a box of buckets (a
// bisection's box or a slab of bucket columns) as each rank's partition
// (halo_exchange.hpp).
#pragma once

#include <mpi.h>

#include <memory>

#include "app/world.hpp"

namespace mps {

// Steps between two placements of the boxes by particle work.
constexpr long kRebalanceEvery = 100;

class MpiWorld final : public World {
 public:
  explicit MpiWorld(MPI_Comm comm = MPI_COMM_WORLD);
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void barrier() override { MPI_Barrier(comm_); }
  int first_failing(bool failed) override;
  void max(std::vector<double>& values) override;
  long sum(long value) override;
  std::unique_ptr<Partition> partition(const PhysicsParams& physics, const RunParams& run,
                                       const ParticleSet& all) override;
  std::shared_ptr<const FileShare> file_share() override;

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

}  // namespace mps

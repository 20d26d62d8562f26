#include "mpi/mpi_world.hpp"

#include <mpi.h>

#include <algorithm>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>

#include "mpi/gather.hpp"
#include "mpi/parallel_hdf5.hpp"
#include "mpi/rank_solver.hpp"
#include "neighbour/bucket_grid.hpp"
#include "solver/step_backend.hpp"

namespace mps {
namespace {

// Boxes of buckets (a bisection or slabs) placed by particle work, a one-bucket halo from
// the peer boxes, re-balanced every kRebalanceEvery steps.
class BoxPartition final : public Partition {
 public:
  BoxPartition(MPI_Comm comm, const PhysicsParams& physics, const RunParams& run,
               const ParticleSet& all)
      : comm_(comm),
        grid_(physics),
        d_(decompose(run.decomposition, grid_, all, ranks(comm))),
        halo_(run.halo),
        halo_given_(run.halo_given) {
    std::int64_t ids = 0;
    for (std::int64_t id : all.id) ids = std::max(ids, id + 1);
    id_count_ = ids;
  }
  // In id order whatever the order of `all`: a restart from a checkpoint written in
  // parallel (rank blocks) starts as one from a gathered checkpoint (sorted by id).
  ParticleSet local_particles(ParticleSet all) override {
    MPI_Comm_rank(comm_, &rank_);
    ParticleSet mine = slab_particles(all, d_, grid_.geometry(), rank_);
    mine.sort_by_id();
    return mine;
  }
  void attach(Solver& s) override {
    const GpuSharing sharing = gpu_sharing(comm_);
    const HaloPath asked = halo_;
    halo_ = halo_path_for(asked, halo_given_, s.backend().state_on_device(), sharing);
    if (halo_ != asked)
      halo_why_ = " (not " + std::string(to_string(asked)) +
                  ": ranks time-share a GPU, no CUDA MPS daemon; " +
                  std::to_string(sharing.ranks_on_gpu) + " on rank 0's)";
    exchange_ = attach_exchange(comm_, id_count_, d_, s, halo_);
  }
  std::string between_steps(Solver& s) override {
    if (s.step_count() == 0 || s.step_count() % kRebalanceEvery != 0) return "";
    const Decomposition before = exchange_->decomposition();
    const std::vector<long> work = exchange_->rebalance(s);
    if (exchange_->decomposition() == before) return "";
    return "step " + std::to_string(s.step_count()) + ": " +
           exchange_->decomposition().describe(work);
  }
  const ParticleSet& owned_output(Solver& s) override {
    exchange_->at(StepHooks::kStepBegin, s);  // current halo positions: full neighbourhoods
    s.update_output_fields();
    owned_ = exchange_->owned(s);
    return owned_;
  }
  const ParticleSet& gather(const ParticleSet& owned) override {
    gathered_ = gather_particles(comm_, owned);
    return gathered_;
  }
  std::string describe(Solver& s) override {
    return std::string(to_string(exchange_->decomposition().kind())) + ", " +
           exchange_->decomposition().describe(exchange_->work_per_rank(s)) +
           " (rebalanced every " + std::to_string(kRebalanceEvery) + " steps; halo " +
           to_string(halo_) + halo_why_ + ": " + exchange_->describe_messages(s) + ")";
  }
  double exchange_seconds() const override { return exchange_ ? exchange_->seconds() : 0; }
  double exchange_bytes() const override { return exchange_ ? double(exchange_->bytes_sent()) : 0; }

 private:
  static int ranks(MPI_Comm comm) {
    int n = 1;
    MPI_Comm_size(comm, &n);
    return n;
  }
  MPI_Comm comm_;
  BucketGrid grid_;
  Decomposition d_;
  HaloPath halo_;
  bool halo_given_;
  std::string halo_why_;  // where the path is not the one asked for
  int rank_ = 0;
  std::int64_t id_count_ = 0;
  std::unique_ptr<HaloExchange> exchange_;
  ParticleSet owned_, gathered_;
};

}  // namespace

MpiWorld::MpiWorld(MPI_Comm comm) : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

int MpiWorld::first_failing(bool failed) {
  int mine = failed ? rank_ : size_, first = size_;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
  return first == size_ ? -1 : first;
}

void MpiWorld::max(std::vector<double>& values) {
  MPI_Allreduce(MPI_IN_PLACE, values.data(), int(values.size()), MPI_DOUBLE, MPI_MAX, comm_);
}

long MpiWorld::sum(long value) {
  MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_LONG, MPI_SUM, comm_);
  return value;
}

std::shared_ptr<const FileShare> MpiWorld::file_share() {
#ifdef MPS_HAVE_PARALLEL_HDF5
  if (size_ > 1) return std::make_shared<ParallelFileShare>(comm_);
#endif
  return nullptr;
}

std::unique_ptr<Partition> MpiWorld::partition(const PhysicsParams& physics, const RunParams& run,
                                               const ParticleSet& all) {
  if (size_ == 1) return World::partition(physics, run, all);
  if (physics.output_pressure != OutputPressure::kRaw)
    throw std::runtime_error(std::string("output.pressure = \"") +
                             to_string(physics.output_pressure) +
                             "\" runs on one rank only (not implemented over several ranks yet)");
  // The shift reads the corrected positions of halo particles, which no exchange sends.
  if (physics.shifting != Shifting::kNone)
    throw std::runtime_error(std::string("physics.shifting = \"") + to_string(physics.shifting) +
                             "\" runs on one rank only (not implemented over several ranks yet)");
  return std::make_unique<BoxPartition>(comm_, physics, run, all);
}

}  // namespace mps

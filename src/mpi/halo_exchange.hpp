// The step hooks of a rank: migration of particles between boxes, a one-bucket halo
// of copies from the peer ranks (those whose boxes touch this rank's box grown by one
// bucket: two for slabs, up to 26 for a 3D bisection), its refresh before each neighbour
// stage, and the global reductions. Only non-blocking point-to-point with the peers per
// step: one message per peer and field.
//
// The migration and the halo's rebuild go with the sort by bucket: every step on the
// CPU, and on the GPU when its list's rebuild check says so on any rank. In between, a
// bucket is the largest radius plus a skin that no two particles can have closed since
// the sort, so the halo still holds every particle within reach of this rank's, and
// the steps refresh only the halo's values, packed where the state lives
// (HaloPath::kSlots). A refresh after a stage comes in halves (StepHooks::overlaps):
// send() packs the sent slots' values as soon as the stage has computed them and
// receive() exchanges and unpacks them once the rest of the stage is queued, so that a
// GPU computes the rest while the values travel. HaloPath::kSlotsAfterStages refreshes
// after the whole stage; HaloPath::kState takes the whole state through the host.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "mpi/decomposition.hpp"
#include "mps/solver.hpp"
#include "neighbour/exchange_boxes.hpp"
#include "physics/halo_values.hpp"

namespace mps {

// Whether the MPI library at run time sends from and receives into device memory
// (Open MPI's MPIX_Query_cuda_support).
bool mpi_takes_device_memory();

// How the ranks share their GPUs.
struct GpuSharing {
  int ranks_on_gpu = 0;     // the ranks of this node on this rank's GPU (0: none)
  bool mps_daemon = false;  // the CUDA MPS daemon's control pipe is there
  // On some rank several ranks' processes take turns on one GPU: without the daemon
  // their kernels never run side by side.
  bool time_shared = false;
};
// Collective over comm: the ranks of this node whose current CUDA device has this
// rank's UUID, whether the MPS daemon's control pipe exists ($CUDA_MPS_PIPE_DIRECTORY,
// else /tmp/nvidia-mps), and whether any rank's GPU is time-shared (the ranks must
// agree on the halo path: its messages differ).
GpuSharing gpu_sharing(MPI_Comm comm);
// The halo path a run takes: the case's, else the split stages (kSlots), except where
// the state is on a time-shared GPU: there a rank's queued rest of a split stage holds
// the GPU while the other ranks' packs, which its messages wait for, queue behind it
// (1.4-1.6x slower steps, profiling/RESULTS.md), so the values go after whole stages.
HaloPath halo_path_for(HaloPath asked, bool asked_by_case, bool state_on_device,
                       const GpuSharing& sharing);

class HaloExchange : public StepHooks {
 public:
  // id_count: one more than the largest particle id of the whole run (ids index arrays).
  HaloExchange(MPI_Comm comm, const Decomposition& d, const GridGeometry& g, std::int64_t id_count,
               HaloPath path = HaloPath::kSlots);
  ~HaloExchange() override;
  HaloExchange(const HaloExchange&) = delete;
  HaloExchange& operator=(const HaloExchange&) = delete;

  // kStepBegin also serves outside step(): before update_output_fields() for output.
  void at(Point point, Solver& solver) override;
  bool overlaps() const override { return path_ == HaloPath::kSlots; }
  void send(Point point, Solver& solver) override;
  void receive(Point point, Solver& solver) override;
  double global_max(double local) override;

  // Places the boxes anew (same kind) by the particle work (collective) and migrates
  // every particle to its new owner, wherever that is; drops the halo, which the next
  // kStepBegin rebuilds. Returns the work each rank owns now (work_per_rank).
  std::vector<long> rebalance(Solver& solver);
  // Collective: the work (fluid 3, wall and dummy 1) of the particles each rank owns.
  std::vector<long> work_per_rank(Solver& solver);
  // Copies of the particles this rank owns (no halo copies).
  ParticleSet owned(Solver& solver);

  const Decomposition& decomposition() const { return d_; }
  HaloPath path() const { return path_; }
  // How a refresh's values travel (for run.log): from the host arrays, the device's
  // memory (a CUDA-aware MPI library) or pinned host memory.
  std::string describe_messages(Solver& solver) const;
  const std::vector<int>& peers() const { return peers_; }
  // Wall-clock seconds spent in the hooks and reductions since construction.
  double seconds() const { return seconds_; }
  // Bytes this rank has sent its peers since construction: halo refreshes, halo
  // rebuilds and migrations (the reductions' few bytes left out).
  std::uint64_t bytes_sent() const { return bytes_sent_; }

 private:
  template <class T>
  using PerPeer = std::vector<std::vector<T>>;  // [k]: to or from peers_[k]

  void set_decomposition(Decomposition d);
  std::vector<long> work_per_rank(const ParticleSet& p) const;
  ExchangeBoxes boxes() const;
  std::vector<std::int64_t> forget_halo();
  long migrate(ParticleSet& p, bool count);
  void rebuild(Solver& solver);
  template <class State>
  void rebuild_with(State& state);
  bool halo_due(Solver& solver);
  void resolve_slots(Solver& solver);
  void refresh(Solver& solver, HaloFields fields);
  void exchange_values(Solver& solver, HaloFields fields);
  static HaloMemory message_memory(const StepBackend& backend);
  void swap_values(HaloFields fields, const real* sent, real* received);
  template <class T>
  void swap_known(const PerPeer<T>& send, PerPeer<T>& recv) const;
  template <class T>
  PerPeer<T> swap(const PerPeer<T>& send) const;

  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0;
  Decomposition d_;
  std::vector<int> peers_;           // ascending ranks
  std::vector<int> peer_index_;      // by rank: its k in peers_, -1 when not a peer
  std::vector<CellBox> peer_boxes_;  // [k]: peers_[k]'s box
  GridGeometry g_;
  std::vector<std::uint8_t> is_halo_;  // by id
  std::vector<int> slot_;              // by id: local index after the latest sort
  // The copies' ids by peer, in the messages' order: every one, and the fluid ones.
  PerPeer<std::int64_t> sent_ids_, halo_ids_, sent_fluid_ids_, halo_fluid_ids_;
  // Local slots after the latest sort, all peers' in one list each; peer k's start at
  // offset k of the list's offsets.
  HaloSlots slots_, offsets_;
  std::vector<real> sent_values_, halo_values_;
  HaloPath path_;
  bool built_ = false;  // a halo is in place
  bool stale_ = true;   // the slots predate the halo or the latest sort
  // The halo copies' positions and velocities are their owners' (refreshed after the
  // corrector, or at the step's begin) until the next step's stages start.
  bool motion_current_ = false;
  long slots_sorts_ = -1;  // the solver's rebuild count the slots were resolved at
  double seconds_ = 0;
  mutable std::uint64_t bytes_sent_ = 0;  // counted where the messages go (const helpers)
};

}  // namespace mps

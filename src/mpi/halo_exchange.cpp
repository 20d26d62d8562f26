#include "mpi/halo_exchange.hpp"

#if __has_include(<mpi-ext.h>)
#include <mpi-ext.h>
#endif

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>

#include "mps/cuda_backend.hpp"
#include "physics/pair_terms.hpp"
#include "solver/step_backend.hpp"

namespace mps {

// Open MPI's extension; a library that cannot say is taken as not CUDA-aware. Asked
// once: the library does not change during a run, and a refresh asks four times a step.
bool mpi_takes_device_memory() {
#if defined(MPIX_CUDA_AWARE_SUPPORT)
  static const bool aware = MPIX_Query_cuda_support() == 1;
  return aware;
#else
  return false;
#endif
}

GpuSharing gpu_sharing(MPI_Comm comm) {
  GpuSharing s;
  MPI_Comm node = MPI_COMM_NULL;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int ranks = 1;
  MPI_Comm_size(node, &ranks);
  std::string mine = cuda_device_uuid();
  mine.resize(32, ' ');  // "" where there is none: no GPU to share
  std::string all(std::size_t(ranks) * 32, ' ');
  MPI_Allgather(mine.data(), 32, MPI_CHAR, all.data(), 32, MPI_CHAR, node);
  MPI_Comm_free(&node);
  for (int r = 0; r < ranks && mine.front() != ' '; ++r)
    s.ranks_on_gpu += all.compare(std::size_t(r) * 32, 32, mine) == 0;
  const char* dir = std::getenv("CUDA_MPS_PIPE_DIRECTORY");
  std::error_code error;
  s.mps_daemon = std::filesystem::exists(
      std::filesystem::path(dir != nullptr && *dir != 0 ? dir : "/tmp/nvidia-mps") / "control",
      error);
  int shared = s.ranks_on_gpu > 1 && !s.mps_daemon;
  MPI_Allreduce(MPI_IN_PLACE, &shared, 1, MPI_INT, MPI_LOR, comm);
  s.time_shared = shared != 0;
  return s;
}

HaloPath halo_path_for(HaloPath asked, bool asked_by_case, bool state_on_device,
                       const GpuSharing& sharing) {
  if (asked_by_case || asked != HaloPath::kSlots) return asked;
  return state_on_device && sharing.time_shared ? HaloPath::kSlotsAfterStages : asked;
}

namespace {

// A migrating particle or a new halo copy travels as its packed record: every field.
using Records = std::vector<unsigned char>;

std::size_t record_count(const Records& r) {
  return r.size() / kParticleRecordBytes;
}

Records concat(const PeerRecords& from) {
  Records all;
  for (const Records& r : from) all.insert(all.end(), r.begin(), r.end());
  return all;
}

CellBox cell_box(const BucketBox& b) {
  CellBox c;
  for (int a = 0; a < 3; ++a) c.lo[a] = b.lo[a], c.hi[a] = b.hi[a];
  return c;
}

// The rebuild's three operations on the whole state on the host (HaloPath::kState, and
// the rebalance), or where the backend keeps it (HaloPath::kSlots: on the GPU, only the
// records travel to the host).
struct HostState {
  ParticleSet& p;
  PeerRecords take_for_peers(ExchangeKind kind, const ExchangeBoxes& b) {
    return mps::take_for_peers(p, kind, b);
  }
  void add_records(ExchangeKind kind, const Records& r) { mps::add_records(p, kind, r); }
  void remove_ids(const std::vector<std::int64_t>& ids) { mps::remove_ids(p, ids); }
};
struct BackendState {
  StepBackend& b;
  PeerRecords take_for_peers(ExchangeKind kind, const ExchangeBoxes& boxes) {
    return b.take_for_peers(kind, boxes);
  }
  void add_records(ExchangeKind kind, const Records& r) { b.add_records(kind, r); }
  void remove_ids(const std::vector<std::int64_t>& ids) { b.remove_ids(ids); }
};

class Timer {
 public:
  explicit Timer(double& total) : total_(total), t0_(MPI_Wtime()) {}
  ~Timer() { total_ += MPI_Wtime() - t0_; }
  Timer(const Timer&) = delete;
  Timer& operator=(const Timer&) = delete;

 private:
  double& total_;
  double t0_;
};

template <class T>
int bytes(const std::vector<T>& v) {
  return static_cast<int>(v.size() * sizeof(T));
}

}  // namespace

HaloExchange::HaloExchange(MPI_Comm comm, const Decomposition& d, const GridGeometry& g,
                           std::int64_t id_count, HaloPath path)
    : d_(d), g_(g), is_halo_(id_count, 0), slot_(id_count, -1), path_(path) {
  MPI_Comm_dup(comm, &comm_);  // keeps the hooks' messages apart from the caller's
  MPI_Comm_rank(comm_, &rank_);
  set_decomposition(d);
}

HaloExchange::~HaloExchange() {
  MPI_Comm_free(&comm_);
}

// The boxes and the peers they give; the halo must have been dropped.
void HaloExchange::set_decomposition(Decomposition d) {
  d_ = std::move(d);
  peers_ = d_.peers(rank_);
  peer_index_.assign(d_.ranks(), -1);
  for (std::size_t k = 0; k < peers_.size(); ++k) peer_index_[peers_[k]] = int(k);
  peer_boxes_.clear();
  for (int q : peers_) peer_boxes_.push_back(cell_box(d_.box(q)));
  for (auto* v : {&sent_ids_, &halo_ids_, &sent_fluid_ids_, &halo_fluid_ids_})
    v->assign(peers_.size(), {});
  slots_ = {};
  stale_ = true;
}

// Receives recv[k] (sized by the caller) from peer k while sending send[k] to it. Peers
// are symmetric and a rank sends one message to each peer per call, so one tag serves.
template <class T>
void HaloExchange::swap_known(const PerPeer<T>& send, PerPeer<T>& recv) const {
  const std::size_t n = peers_.size();
  std::vector<MPI_Request> req(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    MPI_Irecv(recv[k].data(), bytes(recv[k]), MPI_BYTE, peers_[k], 0, comm_, &req[k]);
    MPI_Isend(send[k].data(), bytes(send[k]), MPI_BYTE, peers_[k], 0, comm_, &req[n + k]);
    bytes_sent_ += std::uint64_t(bytes(send[k]));
  }
  MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

// As swap_known, for messages of unknown length: the counts go first.
template <class T>
HaloExchange::PerPeer<T> HaloExchange::swap(const PerPeer<T>& send) const {
  PerPeer<int> counts_out(peers_.size()), counts_in(peers_.size(), std::vector<int>(1, 0));
  for (std::size_t k = 0; k < peers_.size(); ++k)
    counts_out[k] = {static_cast<int>(send[k].size())};
  swap_known(counts_out, counts_in);
  PerPeer<T> recv(peers_.size());
  for (std::size_t k = 0; k < peers_.size(); ++k) recv[k].resize(counts_in[k][0]);
  swap_known(send, recv);
  return recv;
}

namespace {
// After a stage only the fluid has moved: walls move between steps (moving solids).
HaloFields fields_after(StepHooks::Point point) {
  return point == StepHooks::kAfterDensity || point == StepHooks::kAfterWallPressure
             ? HaloFields::kPressure
             : HaloFields::kFluidMotion;
}
}  // namespace

void HaloExchange::at(Point point, Solver& solver) {
  Timer timer(seconds_);
  switch (point) {
    case kStepBegin:
      if (halo_due(solver))
        rebuild(solver);
      else if (!motion_current_)
        refresh(solver, HaloFields::kMotion);  // the corrector moved the owners
      motion_current_ = true;
      return;
    case kAfterSort:  // the split stages' sent slots, in this step's order
      if (path_ != HaloPath::kState) resolve_slots(solver);
      motion_current_ = false;  // the stages move the owners
      return;
    case kAfterCorrect:  // refreshed at the next step's begin instead
      return;
    case kAfterPredict:
    case kAfterCollision:
    case kAfterDensity:
    case kAfterWallPressure:
      refresh(solver, fields_after(point));
      return;
  }
}

// The halves of a refresh after a stage (overlaps()): the pack queued behind the
// stage's sent part, then the messages while the backend computes the rest.
// The corrector's refresh goes here only where the gradient splits: otherwise there is
// no rest to overlap, and a CPU, which rebuilds the halo every step, needs none.
void HaloExchange::send(Point point, Solver& solver) {
  Timer timer(seconds_);
  StepBackend& backend = solver.backend();
  if (point == kAfterCorrect && !backend.splits_stages()) return;
  resolve_slots(solver);
  backend.pack_halo_values(fields_after(point), message_memory(backend));
}

void HaloExchange::receive(Point point, Solver& solver) {
  Timer timer(seconds_);
  if (point == kAfterCorrect && !solver.backend().splits_stages()) return;
  exchange_values(solver, fields_after(point));
  if (point == kAfterCorrect) motion_current_ = true;
}

// Every rank rebuilds together, when any rank's sort is due: a peer's lists hold this
// rank's particles.
bool HaloExchange::halo_due(Solver& solver) {
  int due = path_ == HaloPath::kState || !built_ || solver.backend().rebuild_due();
  MPI_Allreduce(MPI_IN_PLACE, &due, 1, MPI_INT, MPI_LOR, comm_);
  return due != 0;
}

void HaloExchange::rebuild(Solver& solver) {
  if (path_ != HaloPath::kState) {
    BackendState state{solver.backend()};
    rebuild_with(state);
    return;
  }
  solver.pull_host();
  HostState state{solver.local_particles()};
  rebuild_with(state);
  solver.push_host(true);
}

ExchangeBoxes HaloExchange::boxes() const {
  return {g_, cell_box(d_.box(rank_)), peer_boxes_.data(), static_cast<int>(peer_boxes_.size())};
}

// The halo copies' ids, ascending, forgotten here (their removal is the caller's).
std::vector<std::int64_t> HaloExchange::forget_halo() {
  std::vector<std::int64_t> ids;
  for (auto& peer : halo_ids_) {
    for (std::int64_t id : peer) is_halo_[id] = 0, ids.push_back(id);
    peer.clear();
  }
  for (auto& peer : halo_fluid_ids_) peer.clear();
  std::sort(ids.begin(), ids.end());
  built_ = false;
  stale_ = true;
  motion_current_ = false;
  return ids;
}

// The halo dropped, one migration pass, and copies of the particles of this box that lie
// in a peer's box grown by one bucket sent to that peer, whose stencils reach one bucket
// into this box (a particle near an edge or a corner goes to several). A received fluid
// copy is kept as kWall (add_records): the pair terms read wall and fluid neighbours
// alike, while predict, correct and the speed reduction skip walls, so the copies never
// move on their own and the halo never counts in dt.
template <class State>
void HaloExchange::rebuild_with(State& state) {
  state.remove_ids(forget_halo());
  const ExchangeBoxes b = boxes();
  state.add_records(ExchangeKind::kMigrate,
                    concat(swap(state.take_for_peers(ExchangeKind::kMigrate, b))));
  const PeerRecords out = state.take_for_peers(ExchangeKind::kHalo, b);
  const PeerRecords in = swap(out);
  // Both sides see the same records, so they agree on the fluid ones.
  const auto list = [](const Records& r, std::vector<std::int64_t>& all,
                       std::vector<std::int64_t>& fluid) {
    all.clear();
    fluid.clear();
    for (std::size_t m = 0; m < record_count(r); ++m) {
      const unsigned char* record = r.data() + m * kParticleRecordBytes;
      all.push_back(record_id(record));
      if (is_fluid(record_type(record))) fluid.push_back(all.back());
    }
  };
  for (std::size_t k = 0; k < peers_.size(); ++k) {
    list(out[k], sent_ids_[k], sent_fluid_ids_[k]);
    list(in[k], halo_ids_[k], halo_fluid_ids_[k]);
    for (std::int64_t id : halo_ids_[k]) is_halo_[id] = 1;
  }
  state.add_records(ExchangeKind::kHalo, concat(in));
  built_ = true;
  stale_ = true;
}

double HaloExchange::global_max(double local) {
  Timer timer(seconds_);
  double global = local;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return global;
}

// One migration pass over the whole state on the host (ExchangeBoxes::destination).
// With count: returns the active particles here, after the pass, that another rank owns
// (else 0).
long HaloExchange::migrate(ParticleSet& p, bool count) {
  add_records(p, ExchangeKind::kMigrate,
              concat(swap(take_for_peers(p, ExchangeKind::kMigrate, boxes()))));
  long away = 0;
  for (std::size_t i = 0; count && i < p.size(); ++i)
    away += is_active(p.type[i]) && d_.owner(cell_of(p.position[i], g_)) != rank_;
  return away;
}

// Local indices of the sent particles and the halo copies in the current order, after
// a new halo or a sort; the slots path hands them to the backend.
void HaloExchange::resolve_slots(Solver& solver) {
  StepBackend& backend = solver.backend();
  if (!stale_ && slots_sorts_ == solver.rebuild_count()) return;
  const std::vector<std::int64_t>& ids =
      path_ == HaloPath::kState ? solver.local_particles().id : backend.local_ids();
  for (std::size_t i = 0; i < ids.size(); ++i) slot_[ids[i]] = static_cast<int>(i);
  const auto flatten = [&](const PerPeer<std::int64_t>& by_peer, std::vector<int>& slots,
                           std::vector<int>& offset) {
    slots.clear();
    offset.assign(1, 0);
    for (const std::vector<std::int64_t>& peer : by_peer) {
      for (std::int64_t id : peer) slots.push_back(slot_[id]);
      offset.push_back(int(slots.size()));
    }
  };
  flatten(sent_ids_, slots_.sent, offsets_.sent);
  flatten(halo_ids_, slots_.received, offsets_.received);
  flatten(sent_fluid_ids_, slots_.sent_fluid, offsets_.sent_fluid);
  flatten(halo_fluid_ids_, slots_.received_fluid, offsets_.received_fluid);
  if (path_ != HaloPath::kState) backend.set_halo_slots(slots_);
  stale_ = false;
  slots_sorts_ = solver.rebuild_count();
}

// Sends the current values of the particles that went out as halo copies when the halo
// was built, in the same order, and writes the values received into the copies here.
void HaloExchange::refresh(Solver& solver, HaloFields fields) {
  if (path_ == HaloPath::kState) {
    solver.pull_host();
    resolve_slots(solver);
    const ParticleView v = host_view(solver.local_particles());
    pack_halo_slots(fields, v, slots_.sent_for(fields), sent_values_);
    halo_values_.resize(slots_.received_for(fields).size() * halo_width(fields));
    swap_values(fields, sent_values_.data(), halo_values_.data());
    unpack_halo_slots(fields, v, slots_.received_for(fields), halo_values_);
    solver.push_host(false);
    return;
  }
  resolve_slots(solver);
  StepBackend& backend = solver.backend();
  backend.pack_halo_values(fields, message_memory(backend));
  exchange_values(solver, fields);
}

// The packed values to the peers, theirs into the halo copies.
void HaloExchange::exchange_values(Solver& solver, HaloFields fields) {
  StepBackend& backend = solver.backend();
  const HaloBuffers b = backend.packed_halo_values();
  swap_values(fields, b.sent, b.received);
  backend.unpack_halo_values(fields, message_memory(backend));
}

HaloMemory HaloExchange::message_memory(const StepBackend& backend) {
  return backend.state_on_device() && mpi_takes_device_memory() ? HaloMemory::kDevice
                                                                : HaloMemory::kHost;
}

std::string HaloExchange::describe_messages(Solver& solver) const {
  if (path_ == HaloPath::kState) return "the whole state through the host";
  const StepBackend& backend = solver.backend();
  const std::string when = path_ == HaloPath::kSlots && backend.splits_stages()
                               ? ", each stage's sent slots first, the rest while they travel"
                               : ", sent once each stage is whole";
  if (!backend.state_on_device()) return "values packed from the host arrays" + when;
  return (message_memory(backend) == HaloMemory::kDevice
              ? "values packed on the device, sent from device memory (CUDA-aware MPI)"
              : "values packed on the device, staged through pinned host memory (MPI not "
                "CUDA-aware)") +
         when;
}

// `sent` to the peers, the peers' into `received`: the fields' reals a slot, peer k's from
// its slot offset in the fields' slots.
void HaloExchange::swap_values(HaloFields fields, const real* sent, real* received) {
  const std::vector<int>& out = offsets_.sent_for(fields);
  const std::vector<int>& in = offsets_.received_for(fields);
  const int width = halo_width(fields);
  const std::size_t n = peers_.size();
  std::vector<MPI_Request> req(2 * n);
  const int b = int(sizeof(real)) * width;
  for (std::size_t k = 0; k < n; ++k) {
    MPI_Irecv(received + std::size_t(in[k]) * width, (in[k + 1] - in[k]) * b, MPI_BYTE, peers_[k],
              0, comm_, &req[k]);
    MPI_Isend(sent + std::size_t(out[k]) * width, (out[k + 1] - out[k]) * b, MPI_BYTE, peers_[k], 0,
              comm_, &req[n + k]);
    bytes_sent_ += std::uint64_t(out[k + 1] - out[k]) * std::uint64_t(b);
  }
  MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

std::vector<long> HaloExchange::rebalance(Solver& solver) {
  Timer timer(seconds_);
  solver.pull_host();
  ParticleSet& p = solver.local_particles();
  remove_ids(p, forget_halo());
  if (d_.kind() == DecompositionKind::kSlabs) {
    std::vector<long> counts = column_counts(p, g_);
    MPI_Allreduce(MPI_IN_PLACE, counts.data(), static_cast<int>(counts.size()), MPI_LONG, MPI_SUM,
                  comm_);
    set_decomposition(Decomposition::balanced(counts, d_.ranks()));
  } else {
    // A level of the bisection at a time, each level's slice work summed over the ranks:
    // a few box widths of numbers per level, never the whole grid's.
    set_decomposition(Decomposition::bisection(
        [&](const std::vector<SliceRequest>& requests, const Locate& locate) {
          std::vector<long> work = bisection_slices(p, g_, requests, locate);
          MPI_Allreduce(MPI_IN_PLACE, work.data(), static_cast<int>(work.size()), MPI_LONG, MPI_SUM,
                        comm_);
          return work;
        },
        g_, d_.ranks()));
  }
  // Passes until every particle is home; each brings a straggler a bucket nearer.
  const long limit = long(g_.nx) + g_.ny + g_.nz + 1;
  for (long pass = 0;; ++pass) {
    long away = migrate(p, true);
    MPI_Allreduce(MPI_IN_PLACE, &away, 1, MPI_LONG, MPI_SUM, comm_);
    if (away == 0) break;
    if (pass >= limit) throw std::runtime_error("rebalance: particles did not reach their boxes");
  }
  solver.push_host(true);
  return work_per_rank(p);
}

// The work of the particles each rank owns (the halo dropped or not counted), on every rank.
std::vector<long> HaloExchange::work_per_rank(const ParticleSet& p) const {
  long mine = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (is_active(p.type[i]) && !is_halo_[p.id[i]]) mine += is_fluid(p.type[i]) ? 3 : 1;
  std::vector<long> work(d_.ranks(), 0);
  MPI_Allgather(&mine, 1, MPI_LONG, work.data(), 1, MPI_LONG, comm_);
  return work;
}

std::vector<long> HaloExchange::work_per_rank(Solver& solver) {
  solver.pull_host();
  return work_per_rank(solver.local_particles());
}

ParticleSet HaloExchange::owned(Solver& solver) {
  solver.pull_host();
  const ParticleSet& p = solver.local_particles();
  ParticleSet out;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!is_halo_[p.id[i]]) out.append(p, i);
  return out;
}

}  // namespace mps

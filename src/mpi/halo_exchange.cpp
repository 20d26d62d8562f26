#include "mpi/halo_exchange.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "physics/pair_terms.hpp"
#include "solver/step_backend.hpp"

namespace mps {
namespace {

// A migrating particle or a new halo copy travels as its packed record: every field.
using Records = std::vector<unsigned char>;

void pack_record(Records& out, const ParticleSet& p, std::size_t i) {
  out.resize(out.size() + kParticleRecordBytes);
  p.pack(i, out.data() + out.size() - kParticleRecordBytes);
}

std::size_t record_count(const Records& r) {
  return r.size() / kParticleRecordBytes;
}

// How many buckets c lies outside b along the axis where it lies furthest (0 inside).
int distance(const BucketBox& b, const BucketCell& c) {
  int d = 0;
  for (int a = 0; a < 3; ++a) d = std::max({d, b.lo[a] - c[a], c[a] - (b.hi[a] - 1)});
  return d;
}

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
  for (auto* v : {&sent_ids_, &halo_ids_}) v->assign(peers_.size(), {});
  for (auto* v : {&sent_slots_, &halo_slots_}) v->assign(peers_.size(), {});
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

void HaloExchange::at(Point point, Solver& solver) {
  Timer timer(seconds_);
  switch (point) {
    case kStepBegin:
      if (halo_due(solver))
        rebuild(solver);
      else
        refresh(solver, HaloFields::kMotion);  // the corrector moved the owners
      return;
    case kAfterPredict:
    case kAfterCollision:
      refresh(solver, HaloFields::kMotion);
      return;
    case kAfterDensity:
      refresh(solver, HaloFields::kPressure);
      return;
  }
}

// Every rank rebuilds together, when any rank's sort is due: a peer's lists hold this
// rank's particles.
bool HaloExchange::halo_due(Solver& solver) {
  int due = path_ == HaloPath::kState || !built_ || solver.backend().rebuild_due();
  MPI_Allreduce(MPI_IN_PLACE, &due, 1, MPI_INT, MPI_LOR, comm_);
  return due != 0;
}

void HaloExchange::rebuild(Solver& solver) {
  solver.pull_host();
  ParticleSet& p = solver.local_particles();
  drop_halo(p);
  migrate(p, false);
  build_halo(p);
  solver.push_host(true);
}

double HaloExchange::global_max(double local) {
  Timer timer(seconds_);
  double global = local;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return global;
}

void HaloExchange::drop_halo(ParticleSet& p) {
  std::vector<std::uint8_t> drop(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) drop[i] = is_halo_[p.id[i]];
  p.remove_marked(drop);
  for (auto& ids : halo_ids_) {
    for (std::int64_t id : ids) is_halo_[id] = 0;
    ids.clear();
  }
  built_ = false;
  stale_ = true;
}

// One pass: every active particle outside this box goes to its owner when that is a
// peer (a particle moves less than a bucket in a step, so its owner is one), else to
// the peer whose box lies nearest its bucket: the boxes of the peers cover the box grown
// by one bucket, so that peer's box is nearer than this one, and passes repeated bring
// every particle home. Inactive particles stay where they are: no neighbour stage reads
// them. With count: returns the active particles here, after the pass, that another
// rank owns (else 0).
long HaloExchange::migrate(ParticleSet& p, bool count) {
  PerPeer<unsigned char> out(peers_.size());
  std::vector<std::uint8_t> leaving(p.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const BucketCell c = cell_of(p.position[i], g_);
    const int owner = d_.owner(c);
    if (owner == rank_) continue;
    int k = peer_index_[owner];
    if (k < 0) {
      int best = distance(d_.box(rank_), c);
      for (std::size_t q = 0; q < peers_.size(); ++q) {
        const int dq = distance(d_.box(peers_[q]), c);
        if (dq < best) best = dq, k = int(q);
      }
      if (k < 0) continue;  // cannot happen with boxes that tile the grid
    }
    pack_record(out[k], p, i);
    leaving[i] = 1;
  }
  p.remove_marked(leaving);
  for (const Records& from : swap(out))
    for (std::size_t k = 0; k < record_count(from); ++k)
      p.append_packed(from.data() + k * kParticleRecordBytes);
  long away = 0;
  for (std::size_t i = 0; count && i < p.size(); ++i)
    away += is_active(p.type[i]) && d_.owner(cell_of(p.position[i], g_)) != rank_;
  return away;
}

// Copies of the active particles of this box that lie in a peer's box grown by one
// bucket go to that peer, whose stencils reach one bucket into this box (a particle near
// an edge or a corner goes to several). A fluid copy is kept as kWall: the pair terms
// read wall and fluid neighbours alike, while predict, correct and the speed reduction
// skip walls, so the copies never move on their own and the halo never counts in dt.
void HaloExchange::build_halo(ParticleSet& p) {
  PerPeer<unsigned char> out(peers_.size());
  for (auto& ids : sent_ids_) ids.clear();
  const BucketBox& own = d_.box(rank_);
  BucketBox inner = own;  // buckets no peer's halo reaches
  for (int a = 0; a < 3; ++a) inner.lo[a] += 1, inner.hi[a] -= 1;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const BucketCell c = cell_of(p.position[i], g_);
    if (!own.contains(c) || inner.contains(c)) continue;
    for (std::size_t k = 0; k < peers_.size(); ++k) {
      if (!d_.box(peers_[k]).near(c)) continue;
      pack_record(out[k], p, i);
      sent_ids_[k].push_back(p.id[i]);
    }
  }
  const PerPeer<unsigned char> in = swap(out);
  for (std::size_t k = 0; k < peers_.size(); ++k)
    for (std::size_t m = 0; m < record_count(in[k]); ++m) {
      p.append_packed(in[k].data() + m * kParticleRecordBytes);
      if (is_fluid(p.type.back())) p.type.back() = kWall, p.body.back() = kFluidCopy;
      is_halo_[p.id.back()] = 1;
      halo_ids_[k].push_back(p.id.back());
    }
  built_ = true;
  stale_ = true;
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
  flatten(sent_ids_, sent_slots_, sent_offset_);
  flatten(halo_ids_, halo_slots_, halo_offset_);
  if (path_ == HaloPath::kSlots) backend.set_halo_slots(sent_slots_, halo_slots_);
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
    pack_halo_slots(fields, v, sent_slots_, sent_values_);
    swap_values(halo_width(fields));
    unpack_halo_slots(fields, v, halo_slots_, halo_values_);
    solver.push_host(false);
    return;
  }
  resolve_slots(solver);
  solver.backend().read_halo(fields, sent_values_);
  swap_values(halo_width(fields));
  solver.backend().write_halo(fields, halo_values_);
}

// sent_values_ to the peers, halo_values_ from them: `width` reals a slot.
void HaloExchange::swap_values(int width) {
  const std::size_t n = peers_.size();
  halo_values_.resize(std::size_t(halo_offset_.back()) * width);
  std::vector<MPI_Request> req(2 * n);
  const int b = int(sizeof(real)) * width;
  for (std::size_t k = 0; k < n; ++k) {
    MPI_Irecv(halo_values_.data() + std::size_t(halo_offset_[k]) * width,
              (halo_offset_[k + 1] - halo_offset_[k]) * b, MPI_BYTE, peers_[k], 0, comm_, &req[k]);
    MPI_Isend(sent_values_.data() + std::size_t(sent_offset_[k]) * width,
              (sent_offset_[k + 1] - sent_offset_[k]) * b, MPI_BYTE, peers_[k], 0, comm_,
              &req[n + k]);
  }
  MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

std::vector<long> HaloExchange::rebalance(Solver& solver) {
  Timer timer(seconds_);
  solver.pull_host();
  ParticleSet& p = solver.local_particles();
  drop_halo(p);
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

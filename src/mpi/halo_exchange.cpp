#include "mpi/halo_exchange.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

#include "physics/pair_terms.hpp"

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

// What a refresh carries.
struct Motion {
  Vec3 pos, vel;
};
struct Pressure {
  real pressure, number_density;
};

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
                           std::int64_t id_count)
    : d_(d), g_(g), is_halo_(id_count, 0), slot_(id_count, -1) {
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
  solver.pull_host();
  ParticleSet& p = solver.local_particles();
  switch (point) {
    case kStepBegin:
      drop_halo(p);
      migrate(p, false);
      build_halo(p);
      solver.push_host(true);
      return;
    case kAfterPredict:
    case kAfterCollision:
      refresh<Motion>(
          solver,
          [&](int i) {
            return Motion{p.position[i], p.velocity[i]};
          },
          [&](int i, const Motion& m) {
            p.position[i] = m.pos;
            p.velocity[i] = m.vel;
          });
      return;
    case kAfterDensity:
      refresh<Pressure>(
          solver,
          [&](int i) {
            return Pressure{p.pressure[i], p.number_density[i]};
          },
          [&](int i, const Pressure& q) {
            p.pressure[i] = q.pressure;
            p.number_density[i] = q.number_density;
          });
      return;
  }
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
      if (is_fluid(p.type.back())) p.type.back() = kWall;
      is_halo_[p.id.back()] = 1;
      halo_ids_[k].push_back(p.id.back());
    }
  stale_ = true;
}

// Local indices of the sent particles and the halo copies, after the sort by bucket.
void HaloExchange::resolve_slots(const ParticleSet& p) {
  if (!stale_) return;
  for (std::size_t i = 0; i < p.size(); ++i) slot_[p.id[i]] = static_cast<int>(i);
  for (std::size_t k = 0; k < peers_.size(); ++k) {
    sent_slots_[k].clear();
    halo_slots_[k].clear();
    for (std::int64_t id : sent_ids_[k]) sent_slots_[k].push_back(slot_[id]);
    for (std::int64_t id : halo_ids_[k]) halo_slots_[k].push_back(slot_[id]);
  }
  stale_ = false;
}

// Sends the current values of the particles that went out as halo copies at the step's
// begin, in the same order, and writes the values received into the copies here.
template <class T, class Get, class Set>
void HaloExchange::refresh(Solver& solver, Get get, Set set) {
  resolve_slots(solver.local_particles());
  PerPeer<T> out(peers_.size()), in(peers_.size());
  for (std::size_t k = 0; k < peers_.size(); ++k) {
    out[k].reserve(sent_slots_[k].size());
    for (int i : sent_slots_[k]) out[k].push_back(get(i));
    in[k].resize(halo_slots_[k].size());
  }
  swap_known(out, in);
  for (std::size_t k = 0; k < peers_.size(); ++k)
    for (std::size_t m = 0; m < in[k].size(); ++m) set(halo_slots_[k][m], in[k][m]);
  solver.push_host(false);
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

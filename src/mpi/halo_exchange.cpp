#include "mpi/halo_exchange.hpp"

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

enum Side { kLeft = 0, kRight = 1 };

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
  peer_[kLeft] = rank_ > 0 ? rank_ - 1 : MPI_PROC_NULL;
  peer_[kRight] = rank_ + 1 < d_.ranks() ? rank_ + 1 : MPI_PROC_NULL;
}

HaloExchange::~HaloExchange() {
  MPI_Comm_free(&comm_);
}

// Receives recv[s] (sized by the caller) from the neighbour on side s while sending
// send[s] to it. The tag is the direction of travel.
template <class T>
void HaloExchange::swap_known(const Pair<T>& send, Pair<T>& recv) const {
  MPI_Request req[4];
  for (int s : {kLeft, kRight}) {
    MPI_Irecv(recv[s].data(), bytes(recv[s]), MPI_BYTE, peer_[s], 1 - s, comm_, &req[s]);
    MPI_Isend(send[s].data(), bytes(send[s]), MPI_BYTE, peer_[s], s, comm_, &req[2 + s]);
  }
  MPI_Waitall(4, req, MPI_STATUSES_IGNORE);
}

// As swap_known, for messages of unknown length: the counts go first.
template <class T>
HaloExchange::Pair<T> HaloExchange::swap(const Pair<T>& send) const {
  Pair<int> counts_out, counts_in;
  for (int s : {kLeft, kRight}) {
    counts_out[s] = {static_cast<int>(send[s].size())};
    counts_in[s] = {0};  // stays 0 from MPI_PROC_NULL
  }
  swap_known(counts_out, counts_in);
  Pair<T> recv;
  for (int s : {kLeft, kRight}) recv[s].resize(counts_in[s][0]);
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
      migrate(p, 1);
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

// Each pass moves every active particle outside this slab one rank towards its owner.
// Inactive particles stay where they are: no neighbour stage reads them.
void HaloExchange::migrate(ParticleSet& p, int passes) {
  for (int pass = 0; pass < passes; ++pass) {
    Pair<unsigned char> out;
    std::vector<std::uint8_t> leaving(p.size(), 0);
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!is_active(p.type[i])) continue;
      const int owner = d_.owner(column_of(p.position[i], g_));
      if (owner == rank_) continue;
      pack_record(out[owner < rank_ ? kLeft : kRight], p, i);
      leaving[i] = 1;
    }
    p.remove_marked(leaving);
    for (const Records& side : swap(out))
      for (std::size_t k = 0; k < record_count(side); ++k)
        p.append_packed(side.data() + k * kParticleRecordBytes);
  }
}

// Copies of the active particles in the slab's first and last columns go to the
// neighbours, whose stencils reach one bucket into this slab. A fluid copy is kept as
// kWall: the pair terms read wall and fluid neighbours alike, while predict, correct
// and the speed reduction skip walls, so the copies never move on their own and the
// halo never counts in dt.
void HaloExchange::build_halo(ParticleSet& p) {
  Pair<unsigned char> out;
  for (auto& ids : sent_ids_) ids.clear();
  const int first = d_.first_column(rank_), last = d_.end_column(rank_) - 1;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const int column = column_of(p.position[i], g_);
    for (int s : {kLeft, kRight}) {
      if (peer_[s] == MPI_PROC_NULL || column != (s == kLeft ? first : last)) continue;
      pack_record(out[s], p, i);
      sent_ids_[s].push_back(p.id[i]);
    }
  }
  const Pair<unsigned char> in = swap(out);
  for (int s : {kLeft, kRight})
    for (std::size_t k = 0; k < record_count(in[s]); ++k) {
      p.append_packed(in[s].data() + k * kParticleRecordBytes);
      if (is_fluid(p.type.back())) p.type.back() = kWall;
      is_halo_[p.id.back()] = 1;
      halo_ids_[s].push_back(p.id.back());
    }
  stale_ = true;
}

// Local indices of the sent particles and the halo copies, after the sort by bucket.
void HaloExchange::resolve_slots(const ParticleSet& p) {
  if (!stale_) return;
  for (std::size_t i = 0; i < p.size(); ++i) slot_[p.id[i]] = static_cast<int>(i);
  for (int s : {kLeft, kRight}) {
    sent_slots_[s].clear();
    halo_slots_[s].clear();
    for (std::int64_t id : sent_ids_[s]) sent_slots_[s].push_back(slot_[id]);
    for (std::int64_t id : halo_ids_[s]) halo_slots_[s].push_back(slot_[id]);
  }
  stale_ = false;
}

// Sends the current values of the particles that went out as halo copies at the step's
// begin, in the same order, and writes the values received into the copies here.
template <class T, class Get, class Set>
void HaloExchange::refresh(Solver& solver, Get get, Set set) {
  resolve_slots(solver.local_particles());
  Pair<T> out, in;
  for (int s : {kLeft, kRight}) {
    for (int i : sent_slots_[s]) out[s].push_back(get(i));
    in[s].resize(halo_slots_[s].size());
  }
  swap_known(out, in);
  for (int s : {kLeft, kRight})
    for (std::size_t k = 0; k < in[s].size(); ++k) set(halo_slots_[s][k], in[s][k]);
  solver.push_host(false);
}

std::vector<long> HaloExchange::rebalance(Solver& solver) {
  Timer timer(seconds_);
  solver.pull_host();
  ParticleSet& p = solver.local_particles();
  drop_halo(p);
  std::vector<long> counts = column_counts(p, g_);
  MPI_Allreduce(MPI_IN_PLACE, counts.data(), static_cast<int>(counts.size()), MPI_LONG, MPI_SUM,
                comm_);
  Decomposition next = Decomposition::balanced(counts, d_.ranks());
  const int passes = next.passes_from(d_);
  d_ = std::move(next);
  migrate(p, passes);
  solver.push_host(true);
  return counts;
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

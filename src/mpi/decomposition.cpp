#include "mpi/decomposition.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "physics/pair_terms.hpp"

namespace mps {

int column_of(Vec3 r, const GridGeometry& g) {
  const int b = bucket_of(r, g);
  if (b >= 0) return b % g.nx;
  const real fx = (r.x - g.origin_x) * g.inv_side;
  if (!(fx >= 0)) return 0;  // also NaN
  return fx >= real(g.nx) ? g.nx - 1 : static_cast<int>(fx);
}

Decomposition::Decomposition(int columns, int ranks) {
  if (ranks < 1 || columns < ranks)
    throw std::invalid_argument("cannot split " + std::to_string(columns) +
                                " bucket columns into " + std::to_string(ranks) +
                                " slabs of at least one column");
  for (int r = 0; r <= ranks; ++r) cuts_.push_back(int(long(columns) * r / ranks));
}

Decomposition::Decomposition(std::vector<int> cuts) : cuts_(std::move(cuts)) {
  bool ok = cuts_.size() >= 2 && cuts_.front() == 0;
  for (std::size_t k = 1; ok && k < cuts_.size(); ++k) ok = cuts_[k] > cuts_[k - 1];
  if (!ok) throw std::invalid_argument("slab cuts must rise from 0, one column at least each");
}

Decomposition Decomposition::balanced(const std::vector<long>& counts, int ranks) {
  const int columns = static_cast<int>(counts.size());
  Decomposition d(columns, ranks);  // validates; its cuts are replaced below
  long total = 0;
  for (long c : counts) total += c;
  if (total == 0) return d;
  // Cut r goes at the column face where the running count comes nearest r/ranks of
  // the total, kept far enough from both ends that every slab has a column.
  long running = 0;
  int column = 0;
  for (int r = 1; r < ranks; ++r) {
    const long target = (total * r + ranks / 2) / ranks;
    while (column < columns && running < target) running += counts[column++];
    if (column > 0 && target - (running - counts[column - 1]) < running - target)
      running -= counts[--column];  // the cut before the last column lands nearer
    const int lo = d.cuts_[r - 1] + 1, hi = columns - (ranks - r);
    d.cuts_[r] = std::clamp(column, lo, hi);
    while (column < d.cuts_[r]) running += counts[column++];
    while (column > d.cuts_[r]) running -= counts[--column];
  }
  return d;
}

int Decomposition::owner(int column) const {
  const auto it = std::upper_bound(cuts_.begin() + 1, cuts_.end() - 1, column);
  return static_cast<int>(it - (cuts_.begin() + 1));
}

int Decomposition::passes_from(const Decomposition& before) const {
  int passes = 1;
  for (int r = 0; r < before.ranks(); ++r) {
    const int lo = owner(before.first_column(r)), hi = owner(before.end_column(r) - 1);
    passes = std::max({passes, r - lo, hi - r});
  }
  return passes;
}

std::string Decomposition::describe(const std::vector<long>& counts) const {
  std::ostringstream s;
  s << "x columns";
  for (int r = 0; r < ranks(); ++r) {
    long n = 0;
    for (int c = first_column(r); c < end_column(r) && c < int(counts.size()); ++c) n += counts[c];
    s << " [" << first_column(r) << "," << end_column(r) << ") " << n;
  }
  return s.str();
}

std::vector<long> column_counts(const ParticleSet& p, const GridGeometry& g) {
  std::vector<long> counts(g.nx, 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (is_active(p.type[i])) counts[column_of(p.position[i], g)] += is_fluid(p.type[i]) ? 3 : 1;
  return counts;
}

ParticleSet slab_particles(const ParticleSet& p, const Decomposition& d, const GridGeometry& g,
                           int rank) {
  ParticleSet out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (d.owner(column_of(p.position[i], g)) == rank) out.append(p, i);
  }
  return out;
}

}  // namespace mps

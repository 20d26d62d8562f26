#include "mpi/decomposition.hpp"

#include <algorithm>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "physics/pair_terms.hpp"

namespace mps {
namespace {

// The y and z extent of a slab: every bucket of the grid, whatever its size.
constexpr int kWholeAxis = 1 << 20;

int clamp_axis(real f, int n) {
  if (!(f >= 0)) return 0;  // also NaN
  return f >= real(n) ? n - 1 : static_cast<int>(f);
}

int bucket_index(int x, int y, int z, const GridGeometry& g) {
  return x + g.nx * (y + g.ny * z);
}

// Where along [0, width] the work below the cut comes nearest target, within [lo, hi]
// (slices[k]: the work of slice k). The running sum stops at the first slice face that
// reaches the target and steps back one when that face lies nearer, as balanced() does.
int nearest_cut(const std::vector<long>& slices, long target, int lo, int hi) {
  const int width = static_cast<int>(slices.size());
  long running = 0;
  int k = 0;
  while (k < width && running < target) running += slices[k++];
  if (k > 0 && target - (running - slices[k - 1]) < running - target) --k;
  return std::clamp(k, lo, hi);
}

}  // namespace

BucketCell cell_of(Vec3 r, const GridGeometry& g) {
  const int b = bucket_of(r, g);
  if (b >= 0) return {b % g.nx, (b / g.nx) % g.ny, b / (g.nx * g.ny)};
  return {clamp_axis((r.x - g.origin_x) * g.inv_side, g.nx),
          clamp_axis((r.y - g.origin_y) * g.inv_side, g.ny),
          clamp_axis((r.z - g.origin_z) * g.inv_side, g.nz)};
}

int column_of(Vec3 r, const GridGeometry& g) {
  return cell_of(r, g)[0];
}

bool BucketBox::contains(const BucketCell& c) const {
  for (int a = 0; a < 3; ++a)
    if (c[a] < lo[a] || c[a] >= hi[a]) return false;
  return true;
}

bool BucketBox::near(const BucketCell& c) const {
  for (int a = 0; a < 3; ++a)
    if (c[a] < lo[a] - 1 || c[a] > hi[a]) return false;
  return true;
}

bool BucketBox::touches(const BucketBox& o) const {
  for (int a = 0; a < 3; ++a)
    if (o.hi[a] < lo[a] || o.lo[a] > hi[a]) return false;  // [lo - 1, hi + 1) misses o
  return true;
}

long BucketBox::volume() const {
  long v = 1;
  for (int a = 0; a < 3; ++a) v *= hi[a] - lo[a];
  return v;
}

Decomposition::Decomposition(int columns, int ranks) {
  if (ranks < 1 || columns < ranks)
    throw std::invalid_argument("cannot split " + std::to_string(columns) +
                                " bucket columns into " + std::to_string(ranks) +
                                " slabs of at least one column");
  std::vector<int> cuts;
  for (int r = 0; r <= ranks; ++r) cuts.push_back(int(long(columns) * r / ranks));
  *this = Decomposition(std::move(cuts));
}

Decomposition::Decomposition(std::vector<int> cuts) : cuts_(std::move(cuts)) {
  bool ok = cuts_.size() >= 2 && cuts_.front() == 0;
  for (std::size_t k = 1; ok && k < cuts_.size(); ++k) ok = cuts_[k] > cuts_[k - 1];
  if (!ok) throw std::invalid_argument("slab cuts must rise from 0, one column at least each");
  for (std::size_t r = 0; r + 1 < cuts_.size(); ++r)
    boxes_.push_back({{cuts_[r], 0, 0}, {cuts_[r + 1], kWholeAxis, kWholeAxis}});
  root_ = slab_tree(0, ranks());
}

// A balanced search tree over the slabs [first_rank, end_rank).
int Decomposition::slab_tree(int first_rank, int end_rank) {
  if (end_rank - first_rank == 1) return ~first_rank;
  const int mid = (first_rank + end_rank) / 2;
  const int below = slab_tree(first_rank, mid), above = slab_tree(mid, end_rank);
  nodes_.push_back({0, cuts_[mid], below, above});
  return static_cast<int>(nodes_.size()) - 1;
}

Decomposition Decomposition::balanced(const std::vector<long>& counts, int ranks) {
  const int columns = static_cast<int>(counts.size());
  Decomposition d(columns, ranks);  // validates; its cuts are replaced below
  long total = 0;
  for (long c : counts) total += c;
  if (total == 0) return d;
  // Cut r goes at the column face where the running count comes nearest r/ranks of
  // the total, kept far enough from both ends that every slab has a column.
  std::vector<int> cuts = d.cuts_;
  long running = 0;
  int column = 0;
  for (int r = 1; r < ranks; ++r) {
    const long target = (total * r + ranks / 2) / ranks;
    while (column < columns && running < target) running += counts[column++];
    if (column > 0 && target - (running - counts[column - 1]) < running - target)
      running -= counts[--column];  // the cut before the last column lands nearer
    const int lo = cuts[r - 1] + 1, hi = columns - (ranks - r);
    cuts[r] = std::clamp(column, lo, hi);
    while (column < cuts[r]) running += counts[column++];
    while (column > cuts[r]) running -= counts[--column];
  }
  return Decomposition(std::move(cuts));
}

Decomposition Decomposition::bisection(const std::vector<long>& work, const GridGeometry& g,
                                       int ranks) {
  if (ranks < 1 || long(g.nx) * g.ny * g.nz < ranks)
    throw std::invalid_argument("cannot split " + std::to_string(long(g.nx) * g.ny * g.nz) +
                                " buckets into " + std::to_string(ranks) +
                                " boxes of at least one bucket");
  if (work.size() != std::size_t(g.num_buckets()))
    throw std::invalid_argument("bucket work of the wrong size");
  Decomposition d;
  d.kind_ = DecompositionKind::kBisection;
  d.boxes_.resize(ranks);
  d.root_ = d.bisect({{0, 0, 0}, {g.nx, g.ny, g.nz}}, 0, ranks, work, g);
  return d;
}

// Splits box over the ranks [first_rank, first_rank + ranks); returns its tree node.
int Decomposition::bisect(const BucketBox& box, int first_rank, int ranks,
                          const std::vector<long>& work, const GridGeometry& g) {
  if (ranks == 1) {
    boxes_[first_rank] = box;
    return ~first_rank;
  }
  const int lower = ranks / 2, upper = ranks - lower;
  std::array<int, 3> axes{0, 1, 2};
  std::stable_sort(axes.begin(), axes.end(),
                   [&](int a, int b) { return box.hi[a] - box.lo[a] > box.hi[b] - box.lo[b]; });
  for (int axis : axes) {
    const int width = box.hi[axis] - box.lo[axis];
    const long section = box.volume() / width;
    // each side keeps at least a bucket per rank
    const int lo = int((lower + section - 1) / section);
    const int hi = width - int((upper + section - 1) / section);
    if (width < 2 || lo > hi) continue;
    std::vector<long> slices(width, 0);
    for (int z = box.lo[2]; z < box.hi[2]; ++z)
      for (int y = box.lo[1]; y < box.hi[1]; ++y)
        for (int x = box.lo[0]; x < box.hi[0]; ++x) {
          const BucketCell c{x, y, z};
          slices[c[axis] - box.lo[axis]] += work[bucket_index(x, y, z, g)];
        }
    const long total = std::accumulate(slices.begin(), slices.end(), 0L);
    const int k = total == 0 ? std::clamp(int(long(width) * lower / ranks), lo, hi)
                             : nearest_cut(slices, (total * lower + ranks / 2) / ranks, lo, hi);
    BucketBox below = box, above = box;
    below.hi[axis] = above.lo[axis] = box.lo[axis] + k;
    const int b = bisect(below, first_rank, lower, work, g);
    const int a = bisect(above, first_rank + lower, upper, work, g);
    nodes_.push_back({axis, box.lo[axis] + k, b, a});
    return static_cast<int>(nodes_.size()) - 1;
  }
  throw std::invalid_argument("cannot split a box of " + std::to_string(box.volume()) +
                              " buckets into " + std::to_string(ranks) + " boxes");
}

Decomposition Decomposition::make(DecompositionKind kind, const std::vector<long>& work,
                                  const GridGeometry& g, int ranks) {
  if (kind == DecompositionKind::kSlabs) return balanced(column_sums(work, g), ranks);
  return bisection(work, g, ranks);
}

int Decomposition::owner(const BucketCell& c) const {
  int n = root_;
  while (n >= 0) {
    const Node& node = nodes_[n];
    n = c[node.axis] < node.cut ? node.below : node.above;
  }
  return ~n;
}

std::vector<int> Decomposition::peers(int rank) const {
  std::vector<int> out;
  for (int q = 0; q < ranks(); ++q)
    if (q != rank && boxes_[rank].touches(boxes_[q])) out.push_back(q);
  return out;
}

std::string Decomposition::describe(const std::vector<long>& work, const GridGeometry& g) const {
  std::ostringstream s;
  if (kind_ == DecompositionKind::kSlabs) {
    const std::vector<long> counts = column_sums(work, g);
    s << "x columns";
    for (int r = 0; r < ranks(); ++r) {
      long n = 0;
      for (int c = first_column(r); c < end_column(r) && c < int(counts.size()); ++c)
        n += counts[c];
      s << " [" << first_column(r) << "," << end_column(r) << ") " << n;
    }
    return s.str();
  }
  s << "boxes";
  for (int r = 0; r < ranks(); ++r) {
    const BucketBox& b = boxes_[r];
    long n = 0;
    for (int z = b.lo[2]; z < b.hi[2]; ++z)
      for (int y = b.lo[1]; y < b.hi[1]; ++y)
        for (int x = b.lo[0]; x < b.hi[0]; ++x) n += work[bucket_index(x, y, z, g)];
    s << " [" << b.lo[0] << "," << b.hi[0] << ")x[" << b.lo[1] << "," << b.hi[1] << ")";
    if (g.nz > 1) s << "x[" << b.lo[2] << "," << b.hi[2] << ")";
    s << " " << n;
  }
  return s.str();
}

std::vector<long> column_counts(const ParticleSet& p, const GridGeometry& g) {
  std::vector<long> counts(g.nx, 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (is_active(p.type[i])) counts[column_of(p.position[i], g)] += is_fluid(p.type[i]) ? 3 : 1;
  return counts;
}

std::vector<long> bucket_work(const ParticleSet& p, const GridGeometry& g) {
  std::vector<long> work(g.num_buckets(), 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const BucketCell c = cell_of(p.position[i], g);
    work[bucket_index(c[0], c[1], c[2], g)] += is_fluid(p.type[i]) ? 3 : 1;
  }
  return work;
}

std::vector<long> column_sums(const std::vector<long>& work, const GridGeometry& g) {
  std::vector<long> counts(g.nx, 0);
  for (std::size_t b = 0; b < work.size(); ++b) counts[b % g.nx] += work[b];
  return counts;
}

ParticleSet slab_particles(const ParticleSet& p, const Decomposition& d, const GridGeometry& g,
                           int rank) {
  ParticleSet out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (d.owner(cell_of(p.position[i], g)) == rank) out.append(p, i);
  }
  return out;
}

std::vector<long> halo_counts(const ParticleSet& p, const Decomposition& d, const GridGeometry& g) {
  std::vector<long> halo(d.ranks(), 0);
  std::vector<std::vector<int>> peers(d.ranks());
  for (int r = 0; r < d.ranks(); ++r) peers[r] = d.peers(r);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const BucketCell c = cell_of(p.position[i], g);
    for (int q : peers[d.owner(c)])
      if (d.box(q).near(c)) ++halo[q];
  }
  return halo;
}

}  // namespace mps

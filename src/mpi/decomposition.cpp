#include "mpi/decomposition.hpp"

#include <algorithm>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "neighbour/exchange_boxes.hpp"
#include "physics/pair_terms.hpp"

namespace mps {
namespace {

// The y and z extent of a slab: every bucket of the grid, whatever its size.
constexpr int kWholeAxis = 1 << 20;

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

// Where a box may be cut across one axis: [lo, hi] keeps a bucket per rank on each side.
struct CutRange {
  int lo = 0, hi = 0;
  bool feasible = false;
};
using AxisRanges = std::array<CutRange, 3>;

struct AxisCut {
  int axis = -1, cut = 0;
};

// The cut of a box between `lower` of its `count` ranks: on each feasible axis, the slice
// face nearest the lower ranks' share (slices[a]: the work of the box's slices across a);
// of the axes whose share lies within the slack of the best-balanced one's, the one with
// the least work in the two slices beside its cut, the halo the cut makes. Ties go to the
// longer axis, then to x, then y, so a box of uniform work is cut as its longest axis.
AxisCut best_cut(const BucketBox& box, const std::array<std::vector<long>, 3>& slices,
                 const AxisRanges& ranges, int lower, int count) {
  struct Option {
    int axis, cut, width;
    long error, halo;
  };
  std::vector<Option> options;
  const long total = std::accumulate(slices[0].begin(), slices[0].end(), 0L);  // any axis's
  for (int a = 0; a < 3; ++a) {
    if (!ranges[a].feasible) continue;
    const std::vector<long>& s = slices[a];
    const int width = box.hi[a] - box.lo[a];
    const int cut =
        total == 0
            ? std::clamp(int(long(width) * lower / count), ranges[a].lo, ranges[a].hi)
            : nearest_cut(s, (total * lower + count / 2) / count, ranges[a].lo, ranges[a].hi);
    const long below = std::accumulate(s.begin(), s.begin() + cut, 0L);
    const long share = total * lower;  // compared in units of 1/count of the work
    options.push_back({a, cut, width, std::abs(below * count - share), s[cut - 1] + s[cut]});
  }
  long least_error = options.front().error;
  for (const Option& o : options) least_error = std::min(least_error, o.error);
  const double slack = Decomposition::kAxisBalanceSlack * double(total) * count;
  const Option* chosen = nullptr;
  for (const Option& o : options) {
    if (double(o.error) > double(least_error) + slack) continue;
    if (!chosen || o.halo < chosen->halo || (o.halo == chosen->halo && o.width > chosen->width))
      chosen = &o;
  }
  return {chosen->axis, chosen->cut};
}

// Adds the work of bucket c to its slice across each axis of the request's answer.
void add_to_slices(const SliceRequest& q, const BucketCell& c, long work, long* answer) {
  for (int a = 0; a < 3; ++a) {
    answer[c[a] - q.box.lo[a]] += work;
    answer += q.box.hi[a] - q.box.lo[a];
  }
}

}  // namespace

std::size_t slice_count(const SliceRequest& q) {
  std::size_t n = 0;
  for (int a = 0; a < 3; ++a) n += std::size_t(q.box.hi[a] - q.box.lo[a]);
  return n;
}

BucketCell cell_of(Vec3 r, const GridGeometry& g) {
  BucketCell c;
  clamped_cell(r, g, c.data());
  return c;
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

Decomposition Decomposition::bisection(const SliceWork& slices, const GridGeometry& g, int ranks) {
  if (ranks < 1 || long(g.nx) * g.ny * g.nz < ranks)
    throw std::invalid_argument("cannot split " + std::to_string(long(g.nx) * g.ny * g.nz) +
                                " buckets into " + std::to_string(ranks) +
                                " boxes of at least one bucket");
  Decomposition d;
  d.kind_ = DecompositionKind::kBisection;
  d.three_d_ = g.nz > 1;
  d.boxes_.resize(ranks);
  // A box still to place: its ranks [first, first + count), and where the tree points to
  // it (the root, or the below or above side of a node).
  struct Item {
    BucketBox box;
    int first, count;
    int parent;  // node, -1 for the root
    bool above;
  };
  auto link = [&](const Item& item, int code) {
    if (item.parent < 0) {
      d.root_ = code;
    } else {
      (item.above ? d.nodes_[item.parent].above : d.nodes_[item.parent].below) = code;
    }
  };
  // While a level is asked about, its boxes hang in the tree as codes below every rank's.
  const int pending = ~ranks;
  std::vector<Item> level{{{{0, 0, 0}, {g.nx, g.ny, g.nz}}, 0, ranks, -1, false}};
  while (!level.empty()) {
    std::vector<Item> split;
    std::vector<SliceRequest> requests;
    std::vector<AxisRanges> range;  // where each request's box may be cut
    for (const Item& item : level) {
      if (item.count == 1) {
        d.boxes_[item.first] = item.box;
        link(item, ~item.first);
        continue;
      }
      const int lower = item.count / 2, upper = item.count - lower;
      AxisRanges ranges{};
      bool any = false;
      for (int axis = 0; axis < 3; ++axis) {
        const int width = item.box.hi[axis] - item.box.lo[axis];
        const long section = item.box.volume() / width;
        // each side keeps at least a bucket per rank
        const int lo = int((lower + section - 1) / section);
        const int hi = width - int((upper + section - 1) / section);
        ranges[axis] = {lo, hi, width >= 2 && lo <= hi};
        any = any || ranges[axis].feasible;
      }
      if (!any)
        throw std::invalid_argument("cannot split a box of " + std::to_string(item.box.volume()) +
                                    " buckets into " + std::to_string(item.count) + " boxes");
      link(item, pending - int(split.size()));
      split.push_back(item);
      requests.push_back({item.box});
      range.push_back(ranges);
    }
    if (split.empty()) break;
    const Locate locate = [&](const BucketCell& c) {
      int n = d.root_;
      while (n >= 0) {
        const Node& node = d.nodes_[n];
        n = c[node.axis] < node.cut ? node.below : node.above;
      }
      return n <= pending ? pending - n : -1;
    };
    const std::vector<long> work = slices(requests, locate);
    std::vector<Item> next;
    std::size_t offset = 0;
    for (std::size_t k = 0; k < split.size(); ++k) {
      const Item& item = split[k];
      if (offset + slice_count(requests[k]) > work.size())
        throw std::logic_error("bisection: too little slice work");
      std::array<std::vector<long>, 3> mine;
      for (int a = 0; a < 3; ++a) {
        const int width = item.box.hi[a] - item.box.lo[a];
        mine[a].assign(work.begin() + long(offset), work.begin() + long(offset + width));
        offset += width;
      }
      const AxisCut best = best_cut(item.box, mine, range[k], item.count / 2, item.count);
      const int axis = best.axis, cut = best.cut, lower = item.count / 2;
      d.nodes_.push_back({axis, item.box.lo[axis] + cut, 0, 0});
      const int node = static_cast<int>(d.nodes_.size()) - 1;
      link(item, node);
      BucketBox below = item.box, above = item.box;
      below.hi[axis] = above.lo[axis] = item.box.lo[axis] + cut;
      next.push_back({below, item.first, lower, node, false});
      next.push_back({above, item.first + lower, item.count - lower, node, true});
    }
    level = std::move(next);
  }
  return d;
}

Decomposition Decomposition::bisection(const std::vector<long>& work, const GridGeometry& g,
                                       int ranks) {
  if (work.size() != std::size_t(g.num_buckets()))
    throw std::invalid_argument("bucket work of the wrong size");
  return bisection(
      [&](const std::vector<SliceRequest>& requests, const Locate&) {
        std::vector<long> out;
        for (const SliceRequest& q : requests) {
          const std::size_t base = out.size();
          out.resize(base + slice_count(q), 0);
          for (int z = q.box.lo[2]; z < q.box.hi[2]; ++z)
            for (int y = q.box.lo[1]; y < q.box.hi[1]; ++y)
              for (int x = q.box.lo[0]; x < q.box.hi[0]; ++x)
                add_to_slices(q, {x, y, z}, work[bucket_index(x, y, z, g)], out.data() + base);
        }
        return out;
      },
      g, ranks);
}

Decomposition Decomposition::bisection(const ParticleSet& p, const GridGeometry& g, int ranks) {
  return bisection([&](const std::vector<SliceRequest>& requests,
                       const Locate& locate) { return bisection_slices(p, g, requests, locate); },
                   g, ranks);
}

std::vector<long> bisection_slices(const ParticleSet& p, const GridGeometry& g,
                                   const std::vector<SliceRequest>& requests,
                                   const Locate& locate) {
  std::vector<std::size_t> offset(requests.size() + 1, 0);
  for (std::size_t k = 0; k < requests.size(); ++k)
    offset[k + 1] = offset[k] + slice_count(requests[k]);
  std::vector<long> out(offset.back(), 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;
    const BucketCell c = cell_of(p.position[i], g);
    const int k = locate(c);
    if (k < 0) continue;
    add_to_slices(requests[k], c, is_fluid(p.type[i]) ? 3 : 1, out.data() + offset[k]);
  }
  return out;
}

Decomposition Decomposition::make(DecompositionKind kind, const std::vector<long>& work,
                                  const GridGeometry& g, int ranks) {
  if (kind == DecompositionKind::kSlabs) return balanced(column_sums(work, g), ranks);
  return bisection(work, g, ranks);
}

Decomposition Decomposition::make(DecompositionKind kind, const ParticleSet& p,
                                  const GridGeometry& g, int ranks) {
  if (kind == DecompositionKind::kSlabs) return balanced(column_counts(p, g), ranks);
  return bisection(p, g, ranks);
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

std::string Decomposition::describe(const std::vector<long>& work) const {
  std::ostringstream s;
  s << (kind_ == DecompositionKind::kSlabs ? "x columns" : "boxes");
  for (int r = 0; r < ranks(); ++r) {
    const BucketBox& b = boxes_[r];
    const long n = r < int(work.size()) ? work[r] : 0;
    if (kind_ == DecompositionKind::kSlabs) {
      s << " [" << b.lo[0] << "," << b.hi[0] << ") " << n;
      continue;
    }
    s << " [" << b.lo[0] << "," << b.hi[0] << ")x[" << b.lo[1] << "," << b.hi[1] << ")";
    if (three_d_) s << "x[" << b.lo[2] << "," << b.hi[2] << ")";
    s << " " << n;
  }
  return s.str();
}

std::vector<long> Decomposition::rank_work(const std::vector<long>& bucket_work,
                                           const GridGeometry& g) const {
  std::vector<long> work(ranks(), 0);
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x)
        work[owner({x, y, z})] += bucket_work[bucket_index(x, y, z, g)];
  return work;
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

// Boxes of buckets, one per rank, placed by particle work: slabs of bucket columns along
// x, or a recursive coordinate bisection along x, y (and z in 3D).
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "mps/params.hpp"
#include "mps/particles.hpp"
#include "neighbour/bucket_grid.hpp"

namespace mps {

// Bucket coordinates (x, y, z) of a position, each clamped into the grid so that
// inactive particles outside it still have an owner. Agrees with bucket_of inside it.
using BucketCell = std::array<int, 3>;
BucketCell cell_of(Vec3 r, const GridGeometry& g);
// Bucket column (x index) of a position: cell_of(r, g)[0].
int column_of(Vec3 r, const GridGeometry& g);

// Buckets [lo, hi) per axis.
struct BucketBox {
  BucketCell lo{}, hi{};
  bool contains(const BucketCell& c) const;
  // Whether c lies in this box grown by one bucket on every side (faces, edges, corners).
  bool near(const BucketCell& c) const;
  // Whether o overlaps this box grown by one bucket (symmetric in the two boxes).
  bool touches(const BucketBox& o) const;
  long volume() const;
  bool operator==(const BucketBox&) const = default;
};

// What a bisection asks at each level: for each request, one after the other, the work
// in every bucket slice of `box` across x, then across y, then across z (the box's three
// widths of numbers). locate(c): the request whose box holds bucket c, -1 when none does.
struct SliceRequest {
  BucketBox box;
};
// The numbers of one request's answer (its widths summed).
std::size_t slice_count(const SliceRequest& q);
using Locate = std::function<int(const BucketCell&)>;
using SliceWork =
    std::function<std::vector<long>(const std::vector<SliceRequest>&, const Locate& locate)>;

// The slice work of the particles p (fluid 3, wall and dummy 1, inactive 0): a SliceWork
// over this process's particles, in O(p.size()) per level.
std::vector<long> bisection_slices(const ParticleSet& p, const GridGeometry& g,
                                   const std::vector<SliceRequest>& requests, const Locate& locate);

// Rank r owns the buckets of box(r); the boxes tile the grid and each is at least one
// bucket wide on every axis, so a one-bucket halo comes from the ranks whose boxes touch
// this one (peers(r): 2 for slabs, up to 8 in 2D and 26 in 3D for a bisection).
class Decomposition {
 public:
  // Slabs: box(r) holds the bucket columns [cut(r), cut(r + 1)) along x and every y, z.
  // Equal-width slabs; throws std::invalid_argument when columns < ranks.
  Decomposition(int columns, int ranks);
  // Slabs of about the same count; counts[c]: the work in column c (column_counts).
  static Decomposition balanced(const std::vector<long>& counts, int ranks);
  // Explicit cuts: 0 = cuts[0] < cuts[1] < ... < cuts[ranks] = columns.
  explicit Decomposition(std::vector<int> cuts);
  // Recursive coordinate bisection of the grid g: a box is cut where the work on the
  // lower side comes nearest lower/ranks of the box's work, lower = ranks / 2 of its
  // ranks going there, across the axis whose cut has the least work in the two bucket
  // slices beside it (the halo the cut makes) among the axes whose cut lies within
  // kAxisBalanceSlack of the box's work of the best-balanced one's (ties: the longer axis,
  // then x, then y); only axes that can give every rank a bucket. The boxes are split a
  // level at a time: `slices` answers a level's requests at once (bisection_slices, or
  // the same summed over the ranks). Throws std::invalid_argument when the grid has
  // fewer buckets than ranks.
  static Decomposition bisection(const SliceWork& slices, const GridGeometry& g, int ranks);
  static constexpr double kAxisBalanceSlack = 0.01;
  // The same from the work per bucket (bucket_work) or from particles.
  static Decomposition bisection(const std::vector<long>& work, const GridGeometry& g, int ranks);
  static Decomposition bisection(const ParticleSet& p, const GridGeometry& g, int ranks);
  // Either kind from the particles (slabs by column_counts, as balanced()).
  static Decomposition make(DecompositionKind kind, const ParticleSet& p, const GridGeometry& g,
                            int ranks);
  // Either kind from the bucket work (slabs by its column sums).
  static Decomposition make(DecompositionKind kind, const std::vector<long>& work,
                            const GridGeometry& g, int ranks);

  DecompositionKind kind() const { return kind_; }
  int ranks() const { return static_cast<int>(boxes_.size()); }
  const BucketBox& box(int rank) const { return boxes_[rank]; }
  const std::vector<BucketBox>& boxes() const { return boxes_; }
  int owner(const BucketCell& c) const;
  // The ranks other than `rank` whose boxes touch box(rank) grown by one bucket.
  std::vector<int> peers(int rank) const;
  bool operator==(const Decomposition& o) const { return boxes_ == o.boxes_; }

  // Slabs only (empty or meaningless for a bisection): the cuts along x.
  const std::vector<int>& cuts() const { return cuts_; }
  int first_column(int rank) const { return boxes_[rank].lo[0]; }
  int end_column(int rank) const { return boxes_[rank].hi[0]; }
  int owner(int column) const { return owner(BucketCell{column, 0, 0}); }

  // Slabs: "x columns [0,12) 3400 [12,30) 3380 ..."; bisection: "boxes
  // [0,35)x[0,14)x[0,30) 5210 ...": each rank's buckets with its work (work[rank]).
  std::string describe(const std::vector<long>& work) const;
  // The work in each rank's box, from the work per bucket (bucket_work).
  std::vector<long> rank_work(const std::vector<long>& bucket_work, const GridGeometry& g) const;

 private:
  Decomposition() = default;
  int slab_tree(int first_rank, int end_rank);

  // The owner search: node n cuts `axis` at `cut`; below/above name a node (>= 0) or a
  // rank r as ~r (< 0).
  struct Node {
    int axis, cut, below, above;
  };
  DecompositionKind kind_ = DecompositionKind::kSlabs;
  bool three_d_ = false;  // describe() names z
  std::vector<int> cuts_;
  std::vector<BucketBox> boxes_;
  std::vector<Node> nodes_;
  int root_ = ~0;
};

// Work per bucket column, the histogram the slabs are balanced by: a fluid particle
// counts 3 (it is a target of the density, viscosity and gradient stages), a wall or
// dummy particle 1 (density only), an inactive one 0.
std::vector<long> column_counts(const ParticleSet& p, const GridGeometry& g);
// The same work per bucket (x fastest, as bucket_of numbers them): for reports and tests.
std::vector<long> bucket_work(const ParticleSet& p, const GridGeometry& g);
// Column sums of a bucket work: column_counts from bucket_work.
std::vector<long> column_sums(const std::vector<long>& work, const GridGeometry& g);
// The particles of p in rank's box.
ParticleSet slab_particles(const ParticleSet& p, const Decomposition& d, const GridGeometry& g,
                           int rank);

// The halo a decomposition gives on the particles p, as the exchange builds it: for each
// rank the number of active particles of other ranks' boxes that lie in its box grown by
// one bucket. Serial (no MPI): for reports and tests.
std::vector<long> halo_counts(const ParticleSet& p, const Decomposition& d, const GridGeometry& g);

}  // namespace mps

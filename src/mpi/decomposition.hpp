// Slabs of bucket columns along x, one per rank, placed by particle count.
#pragma once

#include <string>
#include <vector>

#include "mps/particles.hpp"
#include "neighbour/bucket_grid.hpp"

namespace mps {

// Bucket column (x index) of a position, clamped into the grid so that inactive
// particles outside it still have an owner. Uses bucket_of, exactly as the sort does.
int column_of(Vec3 r, const GridGeometry& g);

// Rank r owns the bucket columns [cut(r), cut(r + 1)); every slab is at least one
// column wide, so a one-bucket halo comes from the two neighbour ranks only.
class Decomposition {
 public:
  // Equal-width slabs; throws std::invalid_argument when columns < ranks.
  Decomposition(int columns, int ranks);
  // Slabs of about the same count; counts[c]: the work in column c (column_counts).
  static Decomposition balanced(const std::vector<long>& counts, int ranks);
  // Explicit cuts: 0 = cuts[0] < cuts[1] < ... < cuts[ranks] = columns.
  explicit Decomposition(std::vector<int> cuts);

  int ranks() const { return static_cast<int>(cuts_.size()) - 1; }
  int first_column(int rank) const { return cuts_[rank]; }
  int end_column(int rank) const { return cuts_[rank + 1]; }
  const std::vector<int>& cuts() const { return cuts_; }
  int owner(int column) const;
  // Neighbour passes a migration needs to move every particle from its owner under
  // `before` to its owner here (at least 1, for the motion within a step).
  int passes_from(const Decomposition& before) const;
  // "x columns [0,12) 3400 [12,30) 3380 ...": each slab with its count.
  std::string describe(const std::vector<long>& counts) const;

 private:
  std::vector<int> cuts_;
};

// Work per bucket column, the histogram the slabs are balanced by: a fluid particle
// counts 3 (it is a target of the density, viscosity and gradient stages), a wall or
// dummy particle 1 (density only), an inactive one 0.
std::vector<long> column_counts(const ParticleSet& p, const GridGeometry& g);
// The particles of p in rank's slab.
ParticleSet slab_particles(const ParticleSet& p, const Decomposition& d, const GridGeometry& g,
                           int rank);

}  // namespace mps

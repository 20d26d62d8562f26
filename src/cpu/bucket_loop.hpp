// The CPU neighbour engine: the paper's optimisation 1, "1 thread / 1 bucket", with
// OpenMP over loop-1 (target buckets) and the schedule chosen at run time.
#pragma once

#include <algorithm>
#include <cmath>

#include "physics/particle_update.hpp"
#include "physics/particle_view.hpp"

namespace mps {

template <class Term>
void run_bucket_loop(const Term& term, const BucketView& grid) {
#pragma omp parallel for schedule(runtime)
  for (int b = 0; b < grid.num_buckets; ++b) {  // loop-1: target bucket
    const Bucket& target = grid.buckets[b];
    for (int i = target.first; i < target.first + target.count; ++i) {  // loop-2
      if (!term.applies(i)) continue;
      const auto self = term.self(i);
      typename Term::Acc acc{};
      for (int k = 0; k < grid.stencil; ++k) {  // loop-3: neighbour buckets
        const int nb = target.neighbour[k];
        if (nb < 0) continue;
        const Bucket& source = grid.buckets[nb];
        for (int j = source.first; j < source.first + source.count; ++j)  // loop-4
          term.add(acc, self, term.other(j));
      }
      term.finish(i, self, acc);
    }
  }
}

// Per-particle loop for the updates between neighbour stages.
template <class Fn>
void for_each_particle(int n, Fn&& fn) {
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) fn(i);
}

// Largest fluid speed of a host state; fluid_speed2 maps non-finite states to +inf,
// which the reduction keeps.
inline real max_fluid_speed(const ParticleView& p) {
  real max2 = 0;
#pragma omp parallel for reduction(max : max2) schedule(static)
  for (int i = 0; i < p.n; ++i) max2 = std::max(max2, fluid_speed2(p, i));
  return std::sqrt(max2);
}

}  // namespace mps

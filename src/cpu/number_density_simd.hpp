// The paper's future work on CPUs: a SIMD-vectorised number-density pass. Positions are
// copied to SoA arrays after the sort, and each target particle's candidates are the 9
// contiguous row ranges of its 3x3x3 buckets, so the inner loop is a unit-stride
// `omp simd` reduction.
#pragma once

#include <vector>

#include "mps/params.hpp"
#include "physics/pair_terms.hpp"

namespace mps {

struct SoaPositions {  // declared in mps/solver.hpp
  std::vector<real> x, y, z;
  std::vector<unsigned char> active;
};

void number_density_simd(Scheme scheme, const ParticleView& p, const StageConstants& k,
                         const BucketView& grid, SoaPositions& soa);

}  // namespace mps

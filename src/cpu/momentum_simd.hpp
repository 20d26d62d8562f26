// The momentum stages of the CPU's SIMD engine (viscosity, collision, the minimum
// pressure, the pressure gradient in both forms), vectorised like the density pass
// (number_density_simd.cpp): each bucket stages its 9 candidate row ranges into contiguous buffers
// and each fluid target sums over them in one unit-stride `omp simd` loop. The collision, whose
// reach is short, instead sums over only the rows within that reach, straight from the SoA
// (near_rows.hpp). The pair formulas and
// the stores are the pair terms' (physics/pair_terms.hpp).
#pragma once

#include "cpu/staged_candidates.hpp"
#include "mps/params.hpp"
#include "neighbour/bucket_grid.hpp"
#include "physics/pair_terms.hpp"

namespace mps {

void viscosity_simd(Scheme scheme, const ParticleView& p, const StageConstants& k,
                    const BucketView& grid, CandidateSoa& soa);
// The collision sums over the bucket rows within its short reach only (geometry: the
// grid's; drift: BucketGrid::skin, which widens the reach).
void collision_simd(const ParticleView& p, const StageConstants& k, const BucketView& grid,
                    const GridGeometry& geometry, real drift, CandidateSoa& soa);
// The minimum form's least neighbour pressure (MinPressureTerm), vectorised the same way
// (pressure_gradient_simd's minimum form finds and stores it too, so the step skips it).
void min_pressure_simd(const ParticleView& p, const StageConstants& k, const BucketView& grid,
                       CandidateSoa& soa);
void pressure_gradient_simd(Scheme scheme, GradientForm form, const ParticleView& p,
                            const StageConstants& k, const BucketView& grid, CandidateSoa& soa);

}  // namespace mps

// Plain-pointer views of particle and bucket arrays: the same struct points at host
// vectors on the CPU path and at device buffers on the GPU path.
#pragma once

#include <cstdint>

#include "mps/particles.hpp"
#include "mps/real.hpp"

namespace mps {

struct ParticleView {
  Vec3* pos = nullptr;
  Vec3* vel = nullptr;
  Vec3* accel = nullptr;  // scratch: per-particle result of a neighbour stage
  real* pressure = nullptr;
  real* number_density = nullptr;
  real* compression = nullptr;   // physics.density_model = "continuity" only
  real* min_pressure = nullptr;  // the minimum gradient form only
  std::int8_t* type = nullptr;
  std::int16_t* body = nullptr;  // moving solids only (rigid_motion.hpp)
  Vec4* pos4 = nullptr;          // GPU only: position + type, kept in step with pos and type
  int n = 0;
};

// The view of a host particle set's own fields (no scratch: accel, min_pressure and
// pos4 stay null).
inline ParticleView host_view(ParticleSet& p) {
  ParticleView v;
  v.pos = p.position.data();
  v.vel = p.velocity.data();
  v.pressure = p.pressure.data();
  v.number_density = p.number_density.data();
  v.compression = p.compression.data();
  v.type = p.type.data();
  v.body = p.body.data();
  v.n = static_cast<int>(p.size());
  return v;
}

// The paper's bucket struct: its particle range after the sort by bucket, and its
// neighbour buckets as bucket numbers (a linked list of indices, no pointers), -1 past
// the grid edge. 2D grids use the first 9 entries.
struct Bucket {
  int first = 0;
  int count = 0;
  int neighbour[27];
};

struct BucketView {
  const Bucket* buckets = nullptr;
  int num_buckets = 0;
  int stencil = 27;  // 27 in 3D, 9 in 2D
};

}  // namespace mps

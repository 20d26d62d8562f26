// Scalar type of particle data and the small vector type shared by CPU and GPU.
#pragma once

#include <cstdint>

#if defined(__CUDACC__)
#define MPS_HD __host__ __device__ __forceinline__
#else
#define MPS_HD inline
#endif

namespace mps {

#ifdef MPS_DOUBLE
using real = double;
#else
using real = float;  // the paper's single precision particle data
#endif

struct Vec3 {
  real x = 0, y = 0, z = 0;
};

// Position and type in one 16-byte record: the GPU's neighbour loads (one vector load
// per candidate instead of four).
struct alignas(4 * sizeof(real)) Vec4 {
  real x = 0, y = 0, z = 0, w = 0;
};

MPS_HD Vec3 operator+(Vec3 a, Vec3 b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
MPS_HD Vec3 operator-(Vec3 a, Vec3 b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
MPS_HD Vec3 operator*(real s, Vec3 a) {
  return {s * a.x, s * a.y, s * a.z};
}
MPS_HD Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
MPS_HD real dot(Vec3 a, Vec3 b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
MPS_HD real norm2(Vec3 a) {
  return dot(a, a);
}

// Particle kinds, stored as int8 in memory and in output files.
enum ParticleType : std::int8_t {
  kInactive = -1,  // left the domain: kept, counted, excluded from every stage
  kFluid = 0,
  kWall = 1,
  kDummy = 2,  // counts only in the number density
};

// The body of a fluid particle's copy in a peer's halo (src/mpi/halo_exchange.cpp), which
// is typed kWall there so that nothing moves it: what tells the stages that read fluid
// neighbours only (the continuity model's diffusion) that it is fluid.
constexpr std::int16_t kFluidCopy = -1;

}  // namespace mps

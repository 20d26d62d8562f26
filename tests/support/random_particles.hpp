// Random particle sets in a box, built as a plain mps::Case so that any backend can
// run them. The variants stress the bucket engine: crowded buckets (more than the
// paper's 33 particles), empty buckets, particles exactly on bucket faces and at the
// domain's edges, and every particle type.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>

#include "mps/case.hpp"

namespace mps::testing {

struct RandomOptions {
  int dim = 3;
  Scheme scheme = Scheme::kPFlow;
  std::optional<GradientForm> gradient_form;  // default: PhysicsParams'
  GradientCorrection gradient_correction = GradientCorrection::kNone;
  int count = 3000;           // particles of the uniform background
  bool crowded = false;       // a dense cluster of 80 particles inside one bucket
  bool empty_region = false;  // no particle in the buckets [1, 3)^dim
  bool on_faces = false;      // 15 % of the particles snapped to bucket faces
  bool at_edge = false;       // 2 % at the domain's lower and (just inside) upper faces
};

// A new seed each run (printed with every result), or MPS_TEST_SEED's to repeat one.
inline std::uint32_t fresh_seed() {
  if (const char* fixed = std::getenv("MPS_TEST_SEED")) return std::uint32_t(std::stoul(fixed));
  std::random_device device;
  return device();
}

inline std::string describe(const RandomOptions& o, std::uint32_t seed) {
  std::ostringstream s;
  s << o.dim << "D " << to_string(o.scheme) << " "
    << to_string(o.gradient_form.value_or(PhysicsParams{}.gradient_form))
    << (o.gradient_correction == GradientCorrection::kMatrix ? " matrix" : "") << " n=" << o.count
    << (o.crowded ? " crowded" : "") << (o.empty_region ? " empty" : "")
    << (o.on_faces ? " faces" : "") << (o.at_edge ? " edge" : "") << " seed=" << seed;
  return s.str();
}

namespace detail {

// Distinct radii per operator, so a term that reads the wrong radius is caught.
inline PhysicsParams random_physics(const RandomOptions& o) {
  PhysicsParams p;
  p.dim = o.dim;
  p.scheme = o.scheme;
  p.gradient_form = o.gradient_form.value_or(PhysicsParams{}.gradient_form);
  p.gradient_correction = o.gradient_correction;
  p.l0 = 0.01;
  p.re_density = 2.1;
  p.re_gradient = 2.6;
  p.re_laplacian = 3.1;
  p.nu = 1e-3;  // large enough that the viscosity sum is not lost next to anything
  p.sound_speed = 15;
  p.gravity = {0, o.dim == 3 ? 0 : -9.81, o.dim == 3 ? -9.81 : 0};
  p.collision_distance = 0.9;
  return p;
}

inline double bucket_side(const PhysicsParams& p) {
  return std::max({p.re_density, p.re_gradient, p.re_laplacian}) * p.l0 * (1 + p.bucket_skin);
}

// Box sides give about one particle per l0^dim; a fractional number of buckets per side
// so the last bucket is partly outside the domain.
inline void set_domain(PhysicsParams& p, int count) {
  const double side = bucket_side(p);
  const double extent = std::pow(double(count), 1.0 / p.dim) * p.l0;
  const double buckets = std::max(4.0, std::floor(extent / side)) + 0.37;
  p.domain_min = {0, 0, 0};
  p.domain_max = {buckets * side, buckets * side, p.dim == 3 ? buckets * side : 0};
}

inline std::int8_t random_type(std::mt19937& rng) {
  const double u = std::uniform_real_distribution<double>(0, 1)(rng);
  if (u < 0.70) return kFluid;
  if (u < 0.85) return kWall;
  if (u < 0.97) return kDummy;
  return kInactive;
}

inline void add_particle(Case& c, std::mt19937& rng, Vec3 r) {
  std::uniform_real_distribution<float> speed(-1, 1), pressure(-500, 2000);
  c.particles.add(r, {speed(rng), speed(rng), c.physics.dim == 3 ? speed(rng) : 0.0f},
                  random_type(rng));
  c.particles.pressure.back() = pressure(rng);
}

inline real& axis(Vec3& r, int a) {
  return a == 0 ? r.x : (a == 1 ? r.y : r.z);
}

inline bool in_empty_region(Vec3 r, const PhysicsParams& p) {
  const double side = bucket_side(p);
  for (int a = 0; a < p.dim; ++a) {
    const double x = axis(r, a);
    if (x < side || x >= 3 * side) return false;
  }
  return true;
}

// A random point of the box, possibly moved onto a bucket face or the domain edge.
inline Vec3 random_point(const RandomOptions& o, const PhysicsParams& p, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Vec3 r;
  for (int a = 0; a < p.dim; ++a) axis(r, a) = real(u(rng) * p.domain_max[a]);
  const int a = std::uniform_int_distribution<int>(0, p.dim - 1)(rng);
  const double pick = u(rng);
  if (o.on_faces && pick < 0.15) {
    const double side = bucket_side(p);
    const int faces = static_cast<int>(p.domain_max[a] / side);
    axis(r, a) = real(std::uniform_int_distribution<int>(0, faces)(rng) * side);
  } else if (o.at_edge && pick > 0.98) {
    // the lower face itself, or the real next below the upper face (always inside)
    axis(r, a) = pick > 0.99 ? std::nextafter(real(p.domain_max[a]), real(0)) : real(0);
  }
  return r;
}

// A cluster of 80 particles well inside the bucket (3, 3[, 3]).
inline void add_cluster(Case& c, std::mt19937& rng) {
  const double side = bucket_side(c.physics);
  std::uniform_real_distribution<double> u(-0.35 * side, 0.35 * side);
  for (int k = 0; k < 80; ++k) {
    Vec3 r;
    for (int a = 0; a < c.physics.dim; ++a) axis(r, a) = real(3.5 * side + u(rng));
    add_particle(c, rng, r);
  }
}

}  // namespace detail

// Particles with random positions, velocities, pressures and types; ids 0..N-1.
inline Case random_case(const RandomOptions& o, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Case c;
  c.name = "random";
  c.source_path = "<random>";
  c.physics = detail::random_physics(o);
  detail::set_domain(c.physics, o.count);
  c.run.end_time = 1;
  for (int k = 0; k < o.count; ++k) {
    const Vec3 r = detail::random_point(o, c.physics, rng);
    if (o.empty_region && detail::in_empty_region(r, c.physics)) continue;
    detail::add_particle(c, rng, r);
  }
  if (o.crowded) detail::add_cluster(c, rng);
  return c;
}

}  // namespace mps::testing

// The particle fields, listed once. MPS_PARTICLE_FIELDS is the one place a field is
// declared: the host arrays (ParticleSet), the CUDA arrays, the sort, the halo records,
// the gather, HDF5 snapshots and checkpoints and the XDMF index all visit this list
// through for_each_field, so adding a field is one line here.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <type_traits>
#include <vector>

#include "mps/real.hpp"

namespace mps {

// X(element type, name): SoA arrays, the paper's layout.
#define MPS_PARTICLE_FIELDS(X)                                                            \
  X(Vec3, position)                                                                       \
  X(Vec3, velocity)                                                                       \
  X(real, pressure)                                                                       \
  X(real, number_density)                                                                 \
  X(real, compression) /* rho / rho0 - 1 by the continuity equation (density_model) */    \
  X(std::int8_t, type)                                                                    \
  X(std::int16_t, body) /* the solid a wall or dummy particle belongs to (0: the tank) */ \
  X(std::int64_t, id)   /* stable across steps, re-orderings and ranks */

// The fields in arrays of any kind: Array<T> is std::vector on the host, a device
// buffer in the CUDA backend.
template <template <class> class Array>
struct ParticleFields {
#define MPS_DECLARE_FIELD(T, name) Array<T> name;
  MPS_PARTICLE_FIELDS(MPS_DECLARE_FIELD)
#undef MPS_DECLARE_FIELD
};

// Calls fn(name, set.field...) for every field, in the list's order, zipping the same
// field of several sets (host and device, source and destination). Host and device
// code (the GPU sort gathers every field through it).
#ifdef __CUDACC__
#pragma nv_exec_check_disable
#endif
template <class Fn, class... Sets>
MPS_HD void for_each_field(Fn&& fn, Sets&... sets) {
#define MPS_VISIT_FIELD(T, name) fn(#name, sets.name...);
  MPS_PARTICLE_FIELDS(MPS_VISIT_FIELD)
#undef MPS_VISIT_FIELD
}

// Number of fields and the bytes of one particle's record (halo messages).
constexpr int kNumParticleFields = 0
#define MPS_COUNT_FIELD(T, name) +1
    MPS_PARTICLE_FIELDS(MPS_COUNT_FIELD)
#undef MPS_COUNT_FIELD
    ;
constexpr std::size_t kParticleRecordBytes = 0
#define MPS_FIELD_BYTES(T, name) +sizeof(T)
    MPS_PARTICLE_FIELDS(MPS_FIELD_BYTES)
#undef MPS_FIELD_BYTES
    ;

template <class T>
using HostArray = std::vector<T>;

struct ParticleSet : ParticleFields<HostArray> {
  std::size_t size() const { return position.size(); }

  void resize(std::size_t n) {
    for_each_field([n](const char*, auto& a) { a.resize(n); }, *this);
  }
  void reserve(std::size_t n) {
    for_each_field([n](const char*, auto& a) { a.reserve(n); }, *this);
  }
  // A new particle at rest in pressure, id = its index.
  void add(Vec3 r, Vec3 u, std::int8_t t) {
    const std::size_t i = size();
    resize(i + 1);
    position[i] = r;
    velocity[i] = u;
    type[i] = t;
    id[i] = static_cast<std::int64_t>(i);
  }
  // Appends particle i of src, every field.
  void append(const ParticleSet& src, std::size_t i) {
    for_each_field([i](const char*, auto& to, const auto& from) { to.push_back(from[i]); }, *this,
                   src);
  }
  // Removes the particles marked in drop, keeping the order of the others.
  void remove_marked(const std::vector<std::uint8_t>& drop) {
    for_each_field(
        [&](const char*, auto& a) {
          std::size_t k = 0;
          for (std::size_t i = 0; i < a.size(); ++i)
            if (!drop[i]) a[k++] = a[i];
          a.resize(k);
        },
        *this);
  }
  // Every field re-ordered: new k = old order[k].
  template <class Index>
  void reorder(const std::vector<Index>& order) {
    for_each_field(
        [&](const char*, auto& a) {
          std::remove_reference_t<decltype(a)> sorted(order.size());
          for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = a[std::size_t(order[k])];
          a.swap(sorted);
        },
        *this);
  }
  // Every field re-ordered by particle id (files and comparisons that do not depend on
  // the rank count or the sort).
  void sort_by_id() {
    std::vector<std::size_t> order(size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return id[a] < id[b]; });
    reorder(order);
  }
  // True when every field has size() elements.
  bool consistent() const {
    bool ok = true;
    for_each_field([&](const char*, const auto& a) { ok = ok && a.size() == size(); }, *this);
    return ok;
  }

  // Particle i as kParticleRecordBytes bytes (fields in list order), and back.
  void pack(std::size_t i, unsigned char* out) const {
    for_each_field(
        [&](const char*, const auto& a) {
          std::memcpy(out, &a[i], sizeof(a[i]));
          out += sizeof(a[i]);
        },
        *this);
  }
  void append_packed(const unsigned char* in) {
    for_each_field(
        [&](const char*, auto& a) {
          a.emplace_back();
          std::memcpy(&a.back(), in, sizeof(a.back()));
          in += sizeof(a.back());
        },
        *this);
  }

  std::size_t count(std::int8_t t) const {
    std::size_t c = 0;
    for (auto v : type) c += (v == t);
    return c;
  }
};

}  // namespace mps

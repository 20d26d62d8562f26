// The particle fields in device memory (the field list of mps/particles.hpp), with the
// packed position + type records the neighbour loads read.
#pragma once

#include <cuda_runtime.h>

#include "device_buffer.hpp"
#include "mps/particles.hpp"
#include "physics/particle_view.hpp"

namespace mps::cuda {

template <class T>
using DeviceArray = DeviceBuffer<T>;
template <class T>
using DevicePtr = T*;
// Raw device pointers to every field: what a kernel takes by value.
using DeviceFieldPtrs = ParticleFields<DevicePtr>;

struct DeviceParticles : ParticleFields<DeviceArray> {
  DeviceBuffer<Vec4> pos4;  // position + type, kept in step with both (pack_points)

  void resize(std::size_t n) {
    for_each_field([n](const char*, auto& a) { a.resize(n); }, *this);
    pos4.resize(n);
  }
  DeviceFieldPtrs pointers() {
    DeviceFieldPtrs p;
    for_each_field([](const char*, auto*& to, auto& from) { to = from.get(); }, p, *this);
    return p;
  }
  void upload(const ParticleSet& host, cudaStream_t s) {
    for_each_field([s](const char*, auto& d, const auto& h) { d.upload(h.data(), h.size(), s); },
                   *this, host);
  }
  void download(ParticleSet& host, cudaStream_t s) const {
    for_each_field([s](const char*, const auto& d, auto& h) { d.download(h.data(), h.size(), s); },
                   *this, host);
  }
};

}  // namespace mps::cuda

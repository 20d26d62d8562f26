// Output off the critical path (issue 12): a snapshot's particles leave the GPU while it
// steps on. The step's stream copies every field device to device into a staging set
// (tens of microseconds), a side stream brings that set into pinned host memory, and
// the copy handed out completes when that transfer has (ParticleCopy, mps/solver.hpp).
#pragma once

#include <cuda_runtime.h>

#include <memory>
#include <vector>

#include "device_particles.hpp"
#include "mps/solver.hpp"

namespace mps::cuda {

// Host particle arrays registered with CUDA (page-locked), so that a download into them
// is asynchronous and runs at the link's speed.
class PinnedParticles {
 public:
  PinnedParticles() = default;
  ~PinnedParticles() { unpin(); }
  PinnedParticles(const PinnedParticles&) = delete;
  PinnedParticles& operator=(const PinnedParticles&) = delete;
  // n particles, pinned; the contents are not kept when n changes.
  void fit(std::size_t n);
  ParticleSet& set() { return set_; }

 private:
  void unpin();
  ParticleSet set_;
  bool pinned_ = false;
};

class OutputStaging {
 public:
  OutputStaging();
  ~OutputStaging();
  OutputStaging(const OutputStaging&) = delete;
  OutputStaging& operator=(const OutputStaging&) = delete;

  // The first n particles of `from` as they are once the work queued on `stream` so far
  // has run. Costs `stream` one device-to-device copy where the GPU has room for the
  // staging set, else the transfer itself; the host waits for neither.
  std::shared_ptr<ParticleCopy> copy(const DeviceParticles& from, std::size_t n,
                                     cudaStream_t stream);

 private:
  std::shared_ptr<PinnedParticles> free_host_set();
  bool stage_on_device(std::size_t n);

  cudaStream_t side_ = nullptr;
  cudaEvent_t staged_ = nullptr;        // the device-to-device copy is done
  cudaEvent_t staging_free_ = nullptr;  // the last transfer out of the staging set is done
  ParticleFields<DeviceArray> staging_;
  // Host sets in use by copies still held (a snapshot being written, the last good
  // state) or free for the next one: two in turn in a run.
  std::vector<std::shared_ptr<PinnedParticles>> host_sets_;
};

}  // namespace mps::cuda

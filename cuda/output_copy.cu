#include "output_copy.hpp"

#include <utility>

namespace mps::cuda {
namespace {

// Complete when its event has fired; waits for it before it goes, so that its host set
// is never unpinned or reused under a transfer.
class StagedCopy final : public ParticleCopy {
 public:
  StagedCopy(std::shared_ptr<PinnedParticles> host, cudaStream_t done_on)
      : host_(std::move(host)), set_(host_, &host_->set()) {
    MPS_CUDA_CHECK(cudaEventCreateWithFlags(&done_, cudaEventDisableTiming));
    MPS_CUDA_CHECK(cudaEventRecord(done_, done_on));
  }
  ~StagedCopy() override {
    cudaEventSynchronize(done_);
    cudaEventDestroy(done_);
  }
  StagedCopy(const StagedCopy&) = delete;
  StagedCopy& operator=(const StagedCopy&) = delete;
  std::shared_ptr<const ParticleSet> get() override {
    MPS_CUDA_CHECK(cudaEventSynchronize(done_));
    return set_;
  }

 private:
  std::shared_ptr<PinnedParticles> host_;
  std::shared_ptr<const ParticleSet> set_;  // host_'s set, sharing its ownership
  cudaEvent_t done_ = nullptr;
};

}  // namespace

void PinnedParticles::fit(std::size_t n) {
  if (pinned_ && set_.size() == n) return;
  unpin();
  set_.resize(n);
  for_each_field(
      [](const char*, auto& a) {
        if (!a.empty())
          MPS_CUDA_CHECK(
              cudaHostRegister(a.data(), a.size() * sizeof(a[0]), cudaHostRegisterDefault));
      },
      set_);
  pinned_ = true;
}

void PinnedParticles::unpin() {
  if (!pinned_) return;
  for_each_field(
      [](const char*, auto& a) {
        if (!a.empty()) cudaHostUnregister(a.data());
      },
      set_);
  pinned_ = false;
}

OutputStaging::OutputStaging() {
  MPS_CUDA_CHECK(cudaStreamCreateWithFlags(&side_, cudaStreamNonBlocking));
  MPS_CUDA_CHECK(cudaEventCreateWithFlags(&staged_, cudaEventDisableTiming));
  MPS_CUDA_CHECK(cudaEventCreateWithFlags(&staging_free_, cudaEventDisableTiming));
}

OutputStaging::~OutputStaging() {
  cudaStreamSynchronize(side_);
  cudaEventDestroy(staged_);
  cudaEventDestroy(staging_free_);
  cudaStreamDestroy(side_);
}

std::shared_ptr<PinnedParticles> OutputStaging::free_host_set() {
  for (const auto& h : host_sets_)
    if (h.use_count() == 1) return h;
  host_sets_.push_back(std::make_shared<PinnedParticles>());
  return host_sets_.back();
}

// Whether the staging set holds n particles, allocated now if the GPU has room for it
// with a margin left for the run's own growth (scratch, graphs).
bool OutputStaging::stage_on_device(std::size_t n) {
  if (staging_.position.size() == n) return true;
  staging_ = {};
  std::size_t free_bytes = 0, total_bytes = 0;
  MPS_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total_bytes));
  if (n * kParticleRecordBytes + total_bytes / 20 > free_bytes) return false;
  for_each_field([n](const char*, auto& a) { a.resize(n); }, staging_);
  return true;
}

std::shared_ptr<ParticleCopy> OutputStaging::copy(const DeviceParticles& from, std::size_t n,
                                                  cudaStream_t stream) {
  std::shared_ptr<PinnedParticles> host = free_host_set();
  host->fit(n);
  if (!stage_on_device(n)) {
    for_each_field([&](const char*, const auto& d, auto& h) { d.download(h.data(), n, stream); },
                   from, host->set());
    return std::make_shared<StagedCopy>(std::move(host), stream);
  }
  // The stream must not overwrite the staging set while the last transfer reads it.
  MPS_CUDA_CHECK(cudaStreamWaitEvent(stream, staging_free_, 0));
  for_each_field([&](const char*, auto& to, const auto& src) { to.copy_from(src, n, stream); },
                 staging_, from);
  MPS_CUDA_CHECK(cudaEventRecord(staged_, stream));
  MPS_CUDA_CHECK(cudaStreamWaitEvent(side_, staged_, 0));
  for_each_field([&](const char*, const auto& d, auto& h) { d.download(h.data(), n, side_); },
                 staging_, host->set());
  MPS_CUDA_CHECK(cudaEventRecord(staging_free_, side_));
  return std::make_shared<StagedCopy>(std::move(host), side_);
}

}  // namespace mps::cuda

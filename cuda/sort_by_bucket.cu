#include "sort_by_bucket.hpp"

#include <type_traits>

#include <cub/device/device_radix_sort.cuh>

#include "per_particle.cuh"
#include "physics/pair_terms.hpp"

namespace mps::cuda {
namespace {

// First index in sorted[0, n) whose key is >= key.
__device__ int lower_bound(const int* sorted, int n, int key) {
  int lo = 0, hi = n;
  while (lo < hi) {
    const int mid = (lo + hi) >> 1;
    if (sorted[mid] < key)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

// Bucket b's range and its x slices' starts (sort_key_of: keys b * kSlicesPerBucket + s);
// b = num_buckets: the inactive particles.
__global__ void bucket_ranges_kernel(const int* sorted, int n, int num_buckets, int* first,
                                     int* count, int* slice_first) {
  const int b = int(blockIdx.x * blockDim.x + threadIdx.x);
  if (b > num_buckets) return;
  const int key = b * kSlicesPerBucket;
  const int begin = lower_bound(sorted, n, key);
  const int end = lower_bound(sorted, n, key + kSlicesPerBucket);
  first[b] = begin;
  count[b] = end - begin;
  slice_first[key] = begin;
  if (b == num_buckets) return;
  for (int s = 1; s < kSlicesPerBucket; ++s)
    slice_first[key + s] = begin + lower_bound(sorted + begin, end - begin, key + s);
}

int bits_for(int value) {
  int bits = 1;
  while ((1L << bits) <= value) ++bits;
  return bits;
}

}  // namespace

BucketSorter::BucketSorter(int num_particles, int num_buckets)
    : n_(num_particles),
      num_buckets_(num_buckets),
      end_bit_(bits_for(num_buckets * kSlicesPerBucket)),
      keys_(num_particles),
      keys_out_(num_particles),
      index_(num_particles),
      index_out_(num_particles),
      first_(num_buckets + 1),
      count_(num_buckets + 1),
      slice_first_(std::size_t(num_buckets) * kSlicesPerBucket + 1) {
  MPS_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(nullptr, temp_bytes_, keys_.get(), keys_out_.get(),
                                                 index_.get(), index_out_.get(), n_, 0, end_bit_));
  temp_.resize(temp_bytes_);
}

void BucketSorter::sort(const ParticleView& p, const GridGeometry& g, cudaStream_t stream) {
  int* keys = keys_.get();
  int* index = index_.get();
  const int sentinel = num_buckets_ * kSlicesPerBucket;
  launch_per_particle(n_, stream, "bucket keys", [=] __device__(int i) {
    const int key = is_active(p.type[i]) ? sort_key_of(p.pos[i], g) : -1;
    if (key < 0) p.type[i] = kInactive;
    keys[i] = key < 0 ? sentinel : key;
    index[i] = i;
  });
  if (n_ > 0)
    MPS_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(temp_.get(), temp_bytes_, keys_.get(),
                                                   keys_out_.get(), index_.get(), index_out_.get(),
                                                   n_, 0, end_bit_, stream));
  constexpr int kBlock = 256;
  bucket_ranges_kernel<<<(num_buckets_ + 1 + kBlock - 1) / kBlock, kBlock, 0, stream>>>(
      keys_out_.get(), n_, num_buckets_, first_.get(), count_.get(), slice_first_.get());
  MPS_CUDA_LAUNCHED("bucket ranges");
}

void gather_by_order(const int* order, int n, DeviceFieldPtrs from, DeviceFieldPtrs to,
                     Vec4* to_pos4, Vec4* kept_pos4, cudaStream_t stream) {
  launch_per_particle(n, stream, "gather by bucket", [=] __device__(int i) {
    const int old = order[i];
    for_each_field([&](const char*, auto* dst, const auto* src) { dst[i] = src[old]; }, to, from);
    const Vec3 r = from.position[old];
    const Vec4 packed = {r.x, r.y, r.z, real(from.type[old])};
    to_pos4[i] = packed;
    if (kept_pos4) kept_pos4[i] = packed;
  });
}

namespace {

template <class T>
void gather_field(const int* order, int n, T* field, T* scratch, cudaStream_t stream) {
  launch_per_particle(n, stream, "gather a field by bucket",
                      [=] __device__(int i) { scratch[i] = field[order[i]]; });
  MPS_CUDA_CHECK(cudaMemcpyAsync(field, scratch, std::size_t(n) * sizeof(T),
                                 cudaMemcpyDeviceToDevice, stream));
}

}  // namespace

void gather_in_place(const int* order, int n, DeviceFieldPtrs fields, void* scratch, Vec4* pos4,
                     Vec4* kept_pos4, cudaStream_t stream) {
  for_each_field(
      [&](const char*, auto* field) {
        using T = std::remove_pointer_t<decltype(field)>;
        gather_field(order, n, field, static_cast<T*>(scratch), stream);
      },
      fields);
  const Vec3* pos = fields.position;
  const std::int8_t* type = fields.type;
  launch_per_particle(n, stream, "pack points after the gather", [=] __device__(int i) {
    const Vec4 packed = {pos[i].x, pos[i].y, pos[i].z, real(type[i])};
    pos4[i] = packed;
    if (kept_pos4) kept_pos4[i] = packed;
  });
}

void pack_points(const ParticleView& p, cudaStream_t stream) {
  launch_per_particle(p.n, stream, "pack points", [=] __device__(int i) {
    p.pos4[i] = {p.pos[i].x, p.pos[i].y, p.pos[i].z, real(p.type[i])};
  });
}

}  // namespace mps::cuda

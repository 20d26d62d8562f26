#include <algorithm>
#include <stdexcept>
#include <vector>

#include "bench/gpu_bench.hpp"
#include "cuda_backend.hpp"
#include "device_buffer.hpp"
#include "neighbour_search.hpp"

namespace mps::bench {
namespace {

constexpr int kFmaPerThread = 4096;

// Eight independent chains per thread keep the FMA pipes full.
__global__ void fma_kernel(float* out, float seed) {
  float a[8];
#pragma unroll
  for (int k = 0; k < 8; ++k) a[k] = seed + float(threadIdx.x + k);
  for (int it = 0; it < kFmaPerThread / 8; ++it)
#pragma unroll
    for (int k = 0; k < 8; ++k) a[k] = fmaf(a[k], 0.999999f, 1e-7f);
  float s = 0;
#pragma unroll
  for (int k = 0; k < 8; ++k) s += a[k];
  if (s == 12345.0f) out[0] = s;  // keeps the loop alive, never true in practice
}

template <class Fn>
double median_ms(int reps, Fn&& fn) {
  cudaEvent_t a, b;
  MPS_CUDA_CHECK(cudaEventCreate(&a));
  MPS_CUDA_CHECK(cudaEventCreate(&b));
  std::vector<float> t;
  for (int r = 0; r < reps + 2; ++r) {  // two warm-up runs
    MPS_CUDA_CHECK(cudaEventRecord(a));
    fn();
    MPS_CUDA_CHECK(cudaEventRecord(b));
    MPS_CUDA_CHECK(cudaEventSynchronize(b));
    float ms = 0;
    MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, a, b));
    if (r >= 2) t.push_back(ms);
  }
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

Ceilings measure_gpu_ceilings() {
  Ceilings c;
  const std::size_t bytes = std::size_t(1) << 30;
  cuda::DeviceBuffer<unsigned char> src(bytes), dst(bytes);
  MPS_CUDA_CHECK(cudaMemset(src.get(), 1, bytes));
  const double copy_ms = median_ms(10, [&] {
    MPS_CUDA_CHECK(cudaMemcpyAsync(dst.get(), src.get(), bytes, cudaMemcpyDeviceToDevice));
  });
  c.copy_gb_s = 2.0 * double(bytes) / (copy_ms * 1e-3) / 1e9;

  int dev = 0, sms = 0;
  MPS_CUDA_CHECK(cudaGetDevice(&dev));
  MPS_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev));
  const int blocks = sms * 16, threads = 256;
  cuda::DeviceBuffer<float> out(1);
  const double fma_ms = median_ms(10, [&] {
    fma_kernel<<<blocks, threads>>>(out.get(), 1.0f);
    MPS_CUDA_LAUNCHED("fma ceiling");
  });
  c.fp32_tflop_s = 2.0 * double(blocks) * threads * kFmaPerThread / (fma_ms * 1e-3) / 1e12;
  return c;
}

double gpu_free_bytes() {
  std::size_t free_bytes = 0, total = 0;
  MPS_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total));
  return double(free_bytes);
}

namespace {

cuda::CudaBackend& cuda_backend_of(Solver& solver) {
  auto* gpu = dynamic_cast<cuda::CudaBackend*>(&solver.backend());
  if (!gpu) throw std::invalid_argument("needs a solver on the CUDA backend");
  return *gpu;
}

}  // namespace

double time_gpu_pass(Solver& solver, Stage stage, const std::string& engine, int block_size) {
  cuda::CudaBackend* gpu = &cuda_backend_of(solver);
  SolverOptions o;
  o.engine = engine;
  o.block_size = block_size;
  const cuda::EngineConfig keep = gpu->engine();
  gpu->set_engine(cuda::engine_config(o));
  gpu->ensure_list();  // a list engine's build is not part of its pass
  cudaEvent_t a, b;
  MPS_CUDA_CHECK(cudaEventCreate(&a));
  MPS_CUDA_CHECK(cudaEventCreate(&b));
  MPS_CUDA_CHECK(cudaEventRecord(a, gpu->stream()));
  gpu->neighbour_pass(stage);
  MPS_CUDA_CHECK(cudaEventRecord(b, gpu->stream()));
  MPS_CUDA_CHECK(cudaEventSynchronize(b));
  float ms = 0;
  MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, a, b));
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  gpu->set_engine(keep);
  return ms;
}

long gpu_sort_count(Solver& solver) {
  return cuda_backend_of(solver).sort_count();
}

int gpu_list_capacity(Solver& solver) {
  return cuda_backend_of(solver).search().list().capacity();
}

void set_gpu_list_capacity(Solver& solver, int capacity) {
  cuda_backend_of(solver).search().list().set_capacity(capacity);
}

bool gpu_fluid_indexed(Solver& solver) {
  return cuda_backend_of(solver).search().list().view().fluid != nullptr;
}

namespace {

// Mean milliseconds of fn on the stream over reps calls enqueued back to back (after two
// warm-up calls), from one pair of events around them.
template <class Fn>
double mean_ms(cudaStream_t stream, int reps, Fn&& fn) {
  fn();
  fn();
  cudaEvent_t a, b;
  MPS_CUDA_CHECK(cudaEventCreate(&a));
  MPS_CUDA_CHECK(cudaEventCreate(&b));
  MPS_CUDA_CHECK(cudaEventRecord(a, stream));
  for (int r = 0; r < reps; ++r) fn();
  MPS_CUDA_CHECK(cudaEventRecord(b, stream));
  MPS_CUDA_CHECK(cudaEventSynchronize(b));
  float ms = 0;
  MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, a, b));
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  return double(ms) / std::max(reps, 1);
}

// A neighbour search of its own on the solver's current particles, gathering into the
// spare ping-pong side: a rebuild's parts as the solver runs them, leaving the solver's
// sort, tiles and list alone. Only the keys kernel writes the solver's particles: it
// marks those outside the grid inactive, as the solver's next sort would.
class SpareSearch {
 public:
  explicit SpareSearch(cuda::CudaBackend& gpu)
      : gpu_(gpu), n_(int(gpu.device_particles().pos4.size())), search_(gpu.grid(), 0) {
    search_.resize(n_);
    search_.list().set_lists_dummies(gpu.search().list().lists_dummies());  // as the solver's
    search_.set_list_lanes(gpu.search().list().lanes());                    // lists
    cfg_.engine = Engine::kList;
  }
  void sort() { search_.sort(gpu_.device_particles(), n_, stream()); }
  void cut_tiles() { search_.cut_tiles(stream()); }
  void gather() {
    search_.gather(gpu_.device_particles(), gpu_.spare_particles(), n_, cfg_, stream());
  }
  // The whole list of the sorted particles, by the builder in the form asked.
  // The collision's short list as the solver's where the builder writes one.
  void build_list(ListBuilder builder, bool compact) {
    search_.list().set_near_radius(writes_short_list(builder) ? solver_near_radius() : 0);
    cfg_.list_builder = builder;
    cfg_.list_compact = compact;
    search_.build_list(gpu_.spare_particles(), n_, cfg_, stream());
  }
  // build_list's last build once more, in the form and capacity it settled on.
  void launch_list() { search_.launch_list(gpu_.spare_particles(), n_, cfg_, stream()); }
  const cuda::NeighbourList& list() const { return search_.list(); }
  real solver_near_radius() const { return gpu_.search().list().near_radius(); }
  const cuda::NeighbourSearch& search() const { return search_; }
  cudaStream_t stream() const { return gpu_.stream(); }
  int size() const { return n_; }

 private:
  cuda::CudaBackend& gpu_;
  int n_;
  cuda::NeighbourSearch search_;
  cuda::EngineConfig cfg_;
};

template <class T>
std::vector<T> download(const T* device, std::size_t n, cudaStream_t stream) {
  std::vector<T> host(n);
  if (n > 0)
    MPS_CUDA_CHECK(
        cudaMemcpyAsync(host.data(), device, n * sizeof(T), cudaMemcpyDeviceToHost, stream));
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream));
  return host;
}

}  // namespace

RebuildTimes time_gpu_rebuild(Solver& solver, int reps) {
  cuda::CudaBackend& gpu = cuda_backend_of(solver);
  SpareSearch spare(gpu);
  const cudaStream_t stream = spare.stream();
  RebuildTimes t;
  t.sort_ms = mean_ms(stream, reps, [&] { spare.sort(); });
  t.tiles_ms = mean_ms(stream, reps, [&] { spare.cut_tiles(); });
  t.gather_ms = mean_ms(stream, reps, [&] { spare.gather(); });
  for (int b = 0; b < kListBuilders; ++b)
    for (int form = 0; form < 2; ++form) {
      spare.build_list(ListBuilder(b), form == 0);
      if (form == 0) t.compact_fits = spare.list().compact();
      t.list_capacity = spare.list().capacity();
      t.short_list[b] = spare.list().near_radius() > 0;
      t.list_ms[b][form] = mean_ms(stream, reps, [&] { spare.launch_list(); });
    }
  return t;
}

GpuLists gpu_neighbour_lists(Solver& solver, ListBuilder builder, bool compact) {
  cuda::CudaBackend& gpu = cuda_backend_of(solver);
  SpareSearch spare(gpu);
  spare.sort();
  spare.cut_tiles();
  spare.gather();
  spare.build_list(builder, compact);
  const cudaStream_t stream = spare.stream();
  const std::size_t n = std::size_t(spare.size());
  GpuLists lists;
  lists.ids = download(gpu.spare_particles().id.get(), n, stream);
  lists.radius = double(spare.search().list_radius());
  lists.compact = spare.list().compact();
  // One list's entries as ids, particle by particle.
  const auto by_ids = [&](const cuda::DeviceList& v, int capacity) {
    const std::size_t entries = std::size_t(capacity) * n;
    const std::vector<int> count = download(v.count, n, stream);
    const std::vector<int> index = download(v.index, v.index ? entries : 0, stream);
    const std::vector<short> offset = download(v.offset, v.offset ? entries : 0, stream);
    std::vector<std::vector<std::int64_t>> neighbours(n);
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < std::min(count[i], capacity); ++k) {
        const std::size_t e = cuda::list_slot(v.pitch, v.lanes, int(i), k);
        const std::size_t j =
            lists.compact ? std::size_t(long(i) + offset[e]) : std::size_t(index[e]);
        neighbours[i].push_back(lists.ids[j]);
      }
    return neighbours;
  };
  lists.neighbours = by_ids(spare.list().view(), spare.list().capacity());
  if (spare.list().near_radius() > 0) {
    lists.near_radius = double(spare.list().near_radius());
    lists.near_neighbours = by_ids(spare.list().near_view(), spare.list().near_capacity());
  }
  return lists;
}

}  // namespace mps::bench

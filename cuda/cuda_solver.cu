#include "cuda_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include <nvtx3/nvToolsExt.h>

#include "mps/cuda_backend.hpp"
#include "per_particle.cuh"

namespace mps {

int cuda_device_count() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess) {
    cudaGetLastError();  // clear the sticky "no device" error
    return 0;
  }
  return n;
}

std::string cuda_device_description() {
  if (cuda_device_count() == 0) return "";
  int dev = 0;
  cudaDeviceProp prop{};
  MPS_CUDA_CHECK(cudaGetDevice(&dev));
  MPS_CUDA_CHECK(cudaGetDeviceProperties(&prop, dev));
  std::ostringstream s;
  s << prop.name << ", " << prop.multiProcessorCount << " SMs, "
    << double(prop.totalGlobalMem) / (1 << 30) << " GiB, compute capability " << prop.major << "."
    << prop.minor;
  return s.str();
}

// Under mpirun each rank takes the GPU of its node-local rank (round robin, so several
// ranks share a GPU when there are fewer GPUs than ranks).
void select_device_for_rank() {
  const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_RANK");
  const int devices = cuda_device_count();
  if (local == nullptr || devices == 0) return;
  MPS_CUDA_CHECK(cudaSetDevice(std::atoi(local) % devices));
}

std::unique_ptr<Solver> make_cuda_solver(const Case& c, const SolverOptions& options) {
  select_device_for_rank();
  return std::make_unique<cuda::CudaSolver>(c, options);
}

namespace cuda {
namespace {

std::size_t device_bytes_needed(std::size_t n, std::size_t buckets, bool list) {
  std::size_t per_particle =
      2 * (2 * sizeof(Vec3) + 1 + 8) + sizeof(Vec3) + 3 * sizeof(real) + 4 * sizeof(int) + 16;
  if (list)  // the positions of the last sort, a count and a first list of 32-bit entries
    per_particle += sizeof(Vec4) + (NeighbourList::kInitialCapacity + 1) * sizeof(int);
  return n * per_particle + buckets * (27 + 2) * sizeof(int) + (64u << 20);
}

}  // namespace

EngineConfig engine_config(const SolverOptions& o) {
  EngineConfig cfg;
  if (o.engine == "thread") {
    cfg.engine = Engine::kThread;
    cfg.block_size = o.block_size > 0 ? o.block_size : 128;
  } else if (o.engine == "warp") {
    cfg.engine = Engine::kWarp;
    cfg.block_size = o.block_size > 0 ? o.block_size : 128;
    if (cfg.block_size % 32 != 0 || cfg.block_size > 1024)
      throw std::runtime_error("engine warp: --block-size must be a multiple of 32, at most 1024");
  } else if (o.engine.empty() || o.engine == "list" || o.engine == "list-batch1" ||
             o.engine == "list-batch8" || o.engine == "list-wide") {
    // The fastest measured passes and step on an H100 (profiling/RESULTS.md): the
    // default. The variants exist for the benchmark's comparison: one entry at a time,
    // eight at a time, 32-bit entries.
    cfg.engine = Engine::kList;
    cfg.block_size = o.block_size > 0 ? o.block_size : 128;
    cfg.list_batch = o.engine == "list-batch1" ? 1 : (o.engine == "list-batch8" ? 8 : 4);
    cfg.list_compact = o.engine != "list-wide";
  } else if (o.engine == "opt1") {
    cfg.engine = Engine::kOpt1;
    cfg.block_size = o.block_size > 0 ? o.block_size : 64;
  } else if (o.engine == "opt2") {
    cfg.engine = Engine::kOpt2;
    cfg.block_size = o.block_size > 0 ? o.block_size : 64;
  } else {
    throw std::runtime_error("unknown CUDA engine '" + o.engine +
                             "' (opt1, opt2, warp, thread, list, list-batch1, list-batch8, "
                             "list-wide)");
  }
  if (cfg.block_size < 1 || cfg.block_size > 1024)
    throw std::runtime_error("--block-size must be between 1 and 1024");
  return cfg;
}

void CudaSolver::Arrays::resize(std::size_t n) {
  pos.resize(n);
  vel.resize(n);
  pressure.resize(n);
  type.resize(n);
  id.resize(n);
  pos4.resize(n);
}

CudaSolver::CudaSolver(const Case& c, const SolverOptions& options)
    : Solver(c, options), cfg_(engine_config(options)), use_graphs_(options.cuda_graphs) {
  if (cuda_device_count() == 0)
    throw std::runtime_error("no CUDA GPU found; run with --backend cpu");
  std::size_t free_bytes = 0, total_bytes = 0;
  MPS_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total_bytes));
  const std::size_t need =
      device_bytes_needed(particles_.size(), grid_.num_buckets(), cfg_.engine == Engine::kList);
  if (need > free_bytes) {
    std::ostringstream s;
    s << "not enough GPU memory for " << particles_.size() << " particles: need "
      << double(need) / (1 << 30) << " GiB, " << double(free_bytes) / (1 << 30) << " GiB free";
    throw std::runtime_error(s.str());
  }
  MPS_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
  MPS_CUDA_CHECK(cudaMallocHost(&h_dt_, sizeof(double)));
  MPS_CUDA_CHECK(cudaHostAlloc(&h_reductions_, 3 * sizeof(unsigned int), cudaHostAllocMapped));
  std::memset(h_reductions_, 0, 3 * sizeof(unsigned int));
  MPS_CUDA_CHECK(
      cudaHostGetDevicePointer(reinterpret_cast<void**>(&d_reductions_out_), h_reductions_, 0));
  std::vector<int> table(27 * std::size_t(grid_.num_buckets()));
  for (int b = 0; b < grid_.num_buckets(); ++b)
    for (int k = 0; k < 27; ++k) table[27 * std::size_t(b) + k] = grid_.buckets()[b].neighbour[k];
  neighbours_d_.resize(table.size());
  neighbours_d_.upload(table.data(), table.size(), stream_);
  dt_d_.resize(1);
  reductions_d_.resize(4);
  MPS_CUDA_CHECK(cudaMemsetAsync(reductions_d_.get(), 0, 4 * sizeof(unsigned int), stream_));
  list_skin_ = real(grid_.side() * params_.bucket_skin / (1 + params_.bucket_skin));
  for (auto& pair : stage_events_)
    for (cudaEvent_t& e : pair) MPS_CUDA_CHECK(cudaEventCreate(&e));
  upload_state();
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

CudaSolver::~CudaSolver() {
  cudaStreamSynchronize(stream_);
  cudaFreeHost(h_dt_);
  cudaFreeHost(h_reductions_);
  for (auto& pair : stage_events_)
    for (cudaEvent_t e : pair) cudaEventDestroy(e);
  for (StageGraph& g : graphs_)
    if (g.exec) cudaGraphExecDestroy(g.exec);
  cudaStreamDestroy(stream_);
}

std::string CudaSolver::backend_name() const {
  static const char* names[] = {"opt1", "opt2", "warp", "thread", "list"};
  std::ostringstream s;
  s << "cuda (" << cuda_device_description() << "; engine " << names[int(cfg_.engine)] << ", block "
    << cfg_.block_size << ")";
  return s.str();
}

// Copies the host particle arrays into the current device arrays, or back.
void CudaSolver::transfer(bool to_device) {
  const std::size_t n = particles_.size();
  Arrays& a = arrays_[current_];
  auto copy = [&](auto& device, auto& host) {
    if (to_device)
      device.upload(host.data(), n, stream_);
    else
      device.download(host.data(), n, stream_);
  };
  copy(a.pos, particles_.position);
  copy(a.vel, particles_.velocity);
  copy(a.pressure, particles_.pressure);
  copy(a.type, particles_.type);
  copy(a.id, particles_.id);
  copy(density_d_, particles_.number_density);
  if (to_device) {
    pack_points(device_view(), stream_);
    needs_sort_ = true;  // the host may have changed the order
  }
}

void CudaSolver::upload_state() {
  const std::size_t n = particles_.size();
  for (Arrays& a : arrays_) a.resize(n);
  current_ = 0;
  accel_d_.resize(n);
  density_d_.resize(n);
  min_pressure_d_.resize(n);
  sorter_ = std::make_unique<BucketSorter>(int(n), grid_.num_buckets());
  sorted_pos_d_.resize(n);
  transfer(true);
}

void CudaSolver::push_host(bool resized) {
  Solver::push_host(resized);
  if (resized)
    upload_state();
  else
    transfer(true);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

void CudaSolver::load_state(const ParticleSet& particles, double time, long step, double dt) {
  Solver::load_state(particles, time, step, dt);
  upload_state();
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

ParticleView CudaSolver::device_view() {
  Arrays& a = arrays_[current_];
  ParticleView v;
  v.pos = a.pos.get();
  v.vel = a.vel.get();
  v.type = a.type.get();
  v.pos4 = a.pos4.get();
  v.accel = accel_d_.get();
  v.pressure = a.pressure.get();
  v.number_density = density_d_.get();
  v.min_pressure = min_pressure_d_.get();
  v.n = int(particles_.size());
  return v;
}

DeviceBuckets CudaSolver::device_buckets() {
  return {sorter_->first(),       sorter_->count(),    neighbours_d_.get(), sorter_->sorted_keys(),
          int(particles_.size()), grid_.num_buckets(), grid_.stencil(),     list_.view()};
}

void CudaSolver::set_engine(const EngineConfig& cfg) {
  cfg_ = cfg;
  // The displacement check needs the positions of the last sort.
  if (uses_list() && !sorted_pos_valid_) needs_sort_ = true;
}

void CudaSolver::ensure_list() {
  if (!uses_list() || (!list_stale_ && list_.asked_compact() == cfg_.list_compact)) return;
  list_.build(device_view(), device_buckets(), real(grid_.side()), cfg_.list_compact, stream_);
  list_stale_ = false;
}

StageArgs CudaSolver::args() {
  ensure_list();
  StageArgs a;
  a.p = device_view();
  a.k = k_;
  a.g = device_buckets();
  a.cfg = cfg_;
  a.scheme = params_.scheme;
  a.stream = stream_;
  return a;
}

void CudaSolver::upload_dt() {
  *h_dt_ = dt_;  // the previous copy finished: max_fluid_speed() synchronised the stream
  dt_d_.upload(h_dt_, 1, stream_);
}

// The list engine keeps the order (and the list) while every particle is within half
// the skin of where the last sort found it; the other engines sort every step.
void CudaSolver::sort_by_bucket() {
  if (uses_list() && !needs_sort_) return;
  const ParticleView from = device_view();
  sorter_->sort(from, grid_.geometry(), stream_);
  Arrays& src = arrays_[current_];
  Arrays& dst = arrays_[1 - current_];
  gather_by_order(sorter_->order(), from.n,
                  {src.pos.get(), src.vel.get(), src.pressure.get(), src.type.get(), src.id.get(),
                   src.pos4.get()},
                  {dst.pos.get(), dst.vel.get(), dst.pressure.get(), dst.type.get(), dst.id.get(),
                   dst.pos4.get()},
                  stream_);
  current_ = 1 - current_;
  sorted_pos_valid_ = uses_list();
  if (sorted_pos_valid_)
    MPS_CUDA_CHECK(cudaMemcpyAsync(sorted_pos_d_.get(), dst.pos4.get(), from.n * sizeof(Vec4),
                                   cudaMemcpyDeviceToDevice, stream_));
  needs_sort_ = false;
  list_stale_ = true;
  ++sort_count_;
  ensure_list();
}

void CudaSolver::viscosity_and_predict() {
  upload_dt();
  const StageArgs a = args();
  launch_viscosity(a);
  launch_predict(a, dt_d_.get());
}

void CudaSolver::collision() {
  const StageArgs a = args();
  launch_collision(a);
  launch_apply_collision(a, dt_d_.get());
}

void CudaSolver::density_and_pressure() {
  launch_number_density(args());
}

void CudaSolver::min_pressure() {
  launch_min_pressure(args());
}

void CudaSolver::gradient_and_correct() {
  const StageArgs a = args();
  launch_pressure_gradient(a);
  launch_correct(a, dt_d_.get(), grid_.geometry(), uses_list() ? sorted_pos_d_.get() : nullptr,
                 {reductions_d_.get(), d_reductions_out_});
}

// The correction kernel has reduced the step's maxima into h_reductions_.
real CudaSolver::max_fluid_speed() {
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  active_ = long(particles_.size()) - long(h_reductions_[2]);
  float max2[2] = {};
  static_assert(sizeof(float) == sizeof(unsigned int));
  std::memcpy(max2, h_reductions_, sizeof max2);
  const double speed = std::sqrt(double(max2[0]));
  // Sort again before a pair within re could be missing from the lists: two particles
  // approach by at most twice the largest displacement, and the next step moves each
  // by about dt * speed (doubled for the step's acceleration).
  const double reach = std::sqrt(double(max2[1])) + 2 * next_dt(real(speed)) * speed;
  if (2 * reach >= list_skin_) needs_sort_ = true;
  return real(speed);
}

// A step's stages after the sort cost about as much to launch as to run at 225k
// particles: they are captured once per ping-pong side and replayed as one graph.
// The MPI hooks run host code between stages, so with hooks the stages launch one by one.
void CudaSolver::run_stages() {
  if (!use_graphs_ || hooks_ != nullptr) return Solver::run_stages();
  ensure_list();  // builds synchronise, which a capture may not
  const GraphKey key{arrays_[current_].pos.get(),
                     list_.entries(),
                     int(particles_.size()),
                     cfg_.block_size,
                     cfg_.list_batch,
                     cfg_.engine};
  StageGraph& graph = graphs_[current_];
  if (graph.exec == nullptr || !(graph.key == key)) capture(graph, key);
  *h_dt_ = dt_;  // the graph's first node copies it to the device
  nvtxRangePushA("stages (CUDA graph)");
  MPS_CUDA_CHECK(cudaGraphLaunch(graph.exec, stream_));
  nvtxRangePop();
  for (int s = 0; s < kNumStages; ++s)
    if (graph.stages[s]) stage_pending_[s] = true;
}

void CudaSolver::capture(StageGraph& graph, const GraphKey& key) {
  if (graph.exec) MPS_CUDA_CHECK(cudaGraphExecDestroy(graph.exec));
  graph.exec = nullptr;
  bool pending[kNumStages];
  std::copy(std::begin(stage_pending_), std::end(stage_pending_), pending);
  std::fill(std::begin(stage_pending_), std::end(stage_pending_), false);
  MPS_CUDA_CHECK(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
  capturing_ = true;
  cudaGraph_t captured = nullptr;
  try {
    Solver::run_stages();
  } catch (...) {
    capturing_ = false;
    cudaStreamEndCapture(stream_, &captured);
    if (captured) cudaGraphDestroy(captured);
    throw;
  }
  capturing_ = false;
  MPS_CUDA_CHECK(cudaStreamEndCapture(stream_, &captured));
  const cudaError_t made = cudaGraphInstantiate(&graph.exec, captured, 0);
  cudaGraphDestroy(captured);
  MPS_CUDA_CHECK(made);
  graph.key = key;
  for (int s = 0; s < kNumStages; ++s) {
    graph.stages[s] = stage_pending_[s];
    stage_pending_[s] = pending[s];
  }
}

// Inside a capture an event record must become a node of the graph to be timed.
void CudaSolver::record(cudaEvent_t event) {
  if (capturing_)
    MPS_CUDA_CHECK(cudaEventRecordWithFlags(event, stream_, cudaEventRecordExternal));
  else
    MPS_CUDA_CHECK(cudaEventRecord(event, stream_));
}

void CudaSolver::stage_begin(Stage s) {
  if (s == kSort) collect_stage_times();
  nvtxRangePushA(stage_name(s));  // Nsight Systems shows each stage by name
  record(stage_events_[s][0]);
}

void CudaSolver::stage_end(Stage s) {
  record(stage_events_[s][1]);
  nvtxRangePop();
  stage_pending_[s] = true;
}

// Adds the GPU time of the stages of the last step; called before the next one starts.
void CudaSolver::collect_stage_times() {
  for (int s = 0; s < kNumStages; ++s) {
    if (!stage_pending_[s]) continue;
    MPS_CUDA_CHECK(cudaEventSynchronize(stage_events_[s][1]));
    float ms = 0;
    MPS_CUDA_CHECK(cudaEventElapsedTime(&ms, stage_events_[s][0], stage_events_[s][1]));
    stage_seconds_[s] += 1e-3 * ms;
    stage_pending_[s] = false;
  }
}

void CudaSolver::neighbour_pass(Stage stage) {
  const StageArgs a = args();
  switch (stage) {
    case kViscosity:
      return launch_viscosity(a);
    case kCollision:
      return launch_collision(a);
    case kDensity:
      return launch_number_density(a);
    case kMinPressure:
      return launch_min_pressure(a);
    case kGradient:
      return launch_pressure_gradient(a);
    default:
      throw std::invalid_argument("neighbour_pass: not a neighbour stage");
  }
}

const ParticleSet& CudaSolver::host_particles() {
  collect_stage_times();
  transfer(false);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return particles_;
}

const std::vector<Vec3>& CudaSolver::host_accel() {
  accel_d_.download(accel_.data(), accel_.size(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return accel_;
}

const std::vector<real>& CudaSolver::host_min_pressure() {
  min_pressure_d_.download(min_pressure_.data(), min_pressure_.size(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return min_pressure_;
}

}  // namespace cuda
}  // namespace mps

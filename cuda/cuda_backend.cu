#include "cuda_backend.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "mps/cuda_backend.hpp"
#include "per_particle.cuh"
#include "physics/pair_terms.hpp"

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

std::string cuda_device_uuid() {
  if (cuda_device_count() == 0) return "";
  int dev = 0;
  cudaDeviceProp prop{};
  MPS_CUDA_CHECK(cudaGetDevice(&dev));
  MPS_CUDA_CHECK(cudaGetDeviceProperties(&prop, dev));
  static const char* kHex = "0123456789abcdef";
  std::string s;
  for (char byte : prop.uuid.bytes) {
    const auto b = static_cast<unsigned char>(byte);
    s += kHex[b >> 4];
    s += kHex[b & 15];
  }
  return s;
}

namespace {

// Under mpirun each rank takes the GPU of its node-local rank (round robin, so several
// ranks share a GPU when there are fewer GPUs than ranks). The current device is the
// calling thread's: each thread that uses the GPU selects it.
void select_device_for_rank() {
  const int devices = cuda_device_count();
  if (devices == 0) throw std::runtime_error("no CUDA GPU found; run with --backend cpu");
  const char* local = std::getenv("OMPI_COMM_WORLD_LOCAL_RANK");
  if (local != nullptr) MPS_CUDA_CHECK(cudaSetDevice(std::atoi(local) % devices));
}

}  // namespace

void start_cuda_device() {
  select_device_for_rank();
  MPS_CUDA_CHECK(cudaFree(nullptr));  // makes the device's primary context
}

std::unique_ptr<StepBackend> make_cuda_backend(const StepContext& context, ParticleSet particles,
                                               const SolverOptions& options) {
  select_device_for_rank();
  return std::make_unique<cuda::CudaBackend>(context, std::move(particles), options);
}

namespace cuda {
namespace {

// Every field once or twice (the sort's ping-pong; one copy gathers in place), the packed
// records, accel and the minimum pressure, plus the search's share.
std::size_t device_bytes_needed(std::size_t n, std::size_t buckets, std::size_t search_bytes,
                                int copies) {
  const std::size_t per_particle = std::size_t(copies) * (kParticleRecordBytes + sizeof(Vec4)) +
                                   sizeof(Vec3) + sizeof(real) + search_bytes;
  return n * per_particle + buckets * 2 * sizeof(int) + (64u << 20);
}

}  // namespace

EngineConfig engine_config(const SolverOptions& o) {
  const EngineEntry& e = find_engine(Backend::kCuda, o.engine);
  EngineConfig cfg;
  cfg.name = e.name;
  cfg.engine = e.engine;
  cfg.block_size = o.block_size > 0 ? o.block_size : e.default_block;
  cfg.list_batch = e.list_batch;
  cfg.list_compact = e.list_compact;
  cfg.list_builder = e.list_builder;
  cfg.least_pressure_first = e.least_pressure_first;
  cfg.list_lanes = e.list_lanes;
  cfg.collision_list = e.collision_list;
  cfg.collision_in_density = e.collision_in_density;
  cfg.list_interleaved = e.list_lanes > 1 && e.list_interleaved;
  cfg.least_pressure_running = e.least_pressure_first && e.least_pressure_running;
  cfg.fluid_index = e.engine == Engine::kList && e.fluid_index;
  if (cfg.block_size < 1 || cfg.block_size > 1024)
    throw std::runtime_error("--block-size must be between 1 and 1024");
  if ((cfg.engine == Engine::kWarp || cfg.list_lanes > 1) && cfg.block_size % 32 != 0)
    throw std::runtime_error(std::string("engine ") + e.name +
                             ": --block-size must be a multiple of 32, at most 1024");
  return cfg;
}

CudaBackend::CudaBackend(const StepContext& context, ParticleSet particles,
                         const SolverOptions& options)
    : k_(context.k),
      grid_(context.grid),
      scheme_(context.params.scheme),
      gradient_form_(context.params.gradient_form),
      gradient_correction_(context.params.gradient_correction),
      shifting_(context.params.shifting != Shifting::kNone),
      solids_move_(!context.params.motions.empty()),
      collision_(context.params.collision),
      cfg_(engine_config(options)),
      use_graphs_(options.cuda_graphs),
      steps_on_gpu_(options.steps_on_gpu),
      one_copy_(options.one_copy),
      host_(std::move(particles)),
      search_(context.grid, context.params.bucket_skin) {
  std::size_t free_bytes = 0, total_bytes = 0;
  MPS_CUDA_CHECK(cudaMemGetInfo(&free_bytes, &total_bytes));
  const auto need = [&](int copies) {
    return device_bytes_needed(host_.size(), grid_.num_buckets(), search_.bytes_per_particle(cfg_),
                               copies);
  };
  // The largest runs: one copy where two would leave less than a tenth free (CUB's scratch,
  // the tiles and the output's staging are not counted above).
  one_copy_ = one_copy_ || double(need(2)) > 0.9 * double(free_bytes);
  if (need(one_copy_ ? 1 : 2) > free_bytes) {
    std::ostringstream s;
    s << "not enough GPU memory for " << host_.size() << " particles: need "
      << double(need(1)) / (1 << 30) << " GiB with one copy of the fields, "
      << double(free_bytes) / (1 << 30) << " GiB free";
    throw std::runtime_error(s.str());
  }
  MPS_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
  MPS_CUDA_CHECK(cudaEventCreateWithFlags(&packed_, cudaEventDisableTiming));
  MPS_CUDA_CHECK(cudaMallocHost(&h_dt_, sizeof(double)));
  MPS_CUDA_CHECK(cudaHostAlloc(&h_reductions_, 3 * sizeof(unsigned int), cudaHostAllocMapped));
  std::memset(h_reductions_, 0, 3 * sizeof(unsigned int));
  MPS_CUDA_CHECK(
      cudaHostGetDevicePointer(reinterpret_cast<void**>(&d_reductions_out_), h_reductions_, 0));
  dt_d_.resize(1);
  zero_dt_d_.resize(1);
  MPS_CUDA_CHECK(cudaMemsetAsync(zero_dt_d_.get(), 0, sizeof(double), stream_));
  moving_d_.resize(1);
  MPS_CUDA_CHECK(cudaMemsetAsync(moving_d_.get(), 0, sizeof(RigidSteps), stream_));  // none yet
  reductions_d_.resize(StepReductions::kWords);
  MPS_CUDA_CHECK(cudaMemsetAsync(reductions_d_.get(), 0,
                                 StepReductions::kWords * sizeof(unsigned int), stream_));
  timer_.enable(options.profile_stages);
  search_.list().set_lists_dummies(needs_neighbours(kDummy, k_));
  set_engine(cfg_);  // the engine's lists
  upload_state();
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

CudaBackend::~CudaBackend() {
  cudaStreamSynchronize(stream_);
  cudaFreeHost(h_dt_);
  cudaFreeHost(h_reductions_);
  cudaEventDestroy(packed_);
  cudaStreamDestroy(stream_);
}

std::string CudaBackend::name() const {
  std::ostringstream s;
  s << "cuda (" << cuda_device_description() << "; engine " << cfg_.name << ", block "
    << cfg_.block_size << (one_copy_ ? "; one copy of the fields, gathered in place" : "") << ")";
  return s.str();
}

void CudaBackend::set_options(const SolverOptions& options) {
  set_engine(engine_config(options));
  use_graphs_ = options.cuda_graphs;
  steps_on_gpu_ = options.steps_on_gpu;
  timer_.enable(options.profile_stages);
}

void CudaBackend::set_engine(const EngineConfig& cfg) {
  cfg_ = cfg;
  search_.engine_changed(cfg_);
  const bool short_list = cfg_.engine == Engine::kList && cfg_.collision_list && collision_;
  search_.set_collision_distance(short_list ? k_.collision_distance : real(0));
  search_.set_list_lanes(cfg_.list_interleaved ? cfg_.list_lanes : 1);
  search_.set_fluid_index(cfg_.fluid_index);
}

// The host state into the current device arrays; the search sorts before the next step.
void CudaBackend::upload_state() {
  const std::size_t n = host_.size();
  arrays_[0].resize(n);
  arrays_[1].resize(one_copy_ ? 0 : n);
  current_ = 0;
  accel_d_.resize(n);
  // Dead between steps, and as wide as the widest field: the in-place gather's scratch.
  static_assert(sizeof(Vec3) >= sizeof(std::int64_t));
  search_.set_gather_scratch(one_copy_ ? accel_d_.get() : nullptr);
  min_pressure_d_.resize(n);
  host_accel_.assign(n, Vec3{});
  host_min_pressure_.assign(n, real(0));
  search_.resize(int(n));
  arrays_[0].upload(host_, stream_);
  pack_points(device_view(), stream_);
}

void CudaBackend::push_host(bool resized) {
  if (resized) {
    upload_state();
  } else {
    arrays_[current_].upload(host_, stream_);
    pack_points(device_view(), stream_);
    search_.request_rebuild();  // the host may have changed the order
  }
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

DeviceParticles& CudaBackend::spare_particles() {
  if (one_copy_)
    throw std::runtime_error(
        "this solver keeps one copy of the fields: no spare side to gather into");
  return arrays_[1 - current_];
}

ParticleView CudaBackend::device_view() {
  DeviceParticles& a = arrays_[current_];
  ParticleView v;
  v.pos = a.position.get();
  v.vel = a.velocity.get();
  v.type = a.type.get();
  v.body = a.body.get();
  v.pos4 = a.pos4.get();
  v.accel = accel_d_.get();
  v.pressure = a.pressure.get();
  v.number_density = a.number_density.get();
  v.compression = a.compression.get();
  v.min_pressure = min_pressure_d_.get();
  v.n = n();
  return v;
}

StageArgs CudaBackend::args() {
  ensure_list();
  StageArgs a;
  a.p = device_view();
  a.k = k_;
  a.g = search_.buckets(n());
  a.cfg = cfg_;
  a.scheme = scheme_;
  a.gradient_form = gradient_form_;
  a.gradient_correction = gradient_correction_;
  a.stream = stream_;
  return a;
}

StageArgs CudaBackend::args(StagePart part) {
  StageArgs a = args();
  if (part != StagePart::kAll) a.g.subset = {sent_flags_d_.get(), part == StagePart::kSent};
  return a;
}

// The flags must be those of the current order: set after the latest sort.
bool CudaBackend::splits_now() const {
  return splits_stages() && flags_sort_ == search_.sort_count() &&
         sent_flags_d_.size() == host_.size();
}

bool CudaBackend::part_now(StagePart& part, bool splittable) {
  if (part == StagePart::kAll) return true;
  if (splittable && splits_now()) {
    split_parts_ += part == StagePart::kSent;
    return true;
  }
  if (part == StagePart::kRest) return false;
  part = StagePart::kAll;
  return true;
}

template <class Update>
void CudaBackend::finish_part(StagePart part, DeferredUpdate deferred, Update&& update) {
  if (part == StagePart::kSent) {
    deferred_ = deferred;
    return;
  }
  deferred_ = DeferredUpdate::kNone;
  update();
}

void CudaBackend::upload_dt(double dt) {
  if (dt_on_device_) return;  // the step loop's last kernel wrote it
  ++dt_uploads_;
  *h_dt_ = dt;  // the previous copy finished: max_fluid_speed() synchronised the stream
  dt_d_.upload(h_dt_, 1, stream_);
}

// A due rebuild (sort, tiles, list) replays as one CUDA graph: launched one by one, its
// dozen kernels and copies cost more in launch latency than on the GPU.
void CudaBackend::sort_by_bucket() {
  take_collided();
  if (search_.due(cfg_)) {
    DeviceParticles& from = arrays_[current_];
    DeviceParticles& to = arrays_[sorted_side(current_)];
    search_.prepare_rebuild(n(), cfg_);
    const auto launches = [&] { search_.launch_rebuild(from, to, n(), cfg_, stream_); };
    if (use_graphs_)
      rebuild_graphs_[current_].launch(search_.rebuild_key(from, n(), cfg_), stream_, timer_,
                                       launches);
    else
      launches();
    current_ = sorted_side(current_);
    search_.finish_rebuild(to, n(), cfg_, stream_);
  }
  ensure_list();
}

void CudaBackend::move_solids(const RigidSteps& steps) {
  launch_move_solids(device_view(), steps, stream_);
  moving_d_.upload(&steps, 1, stream_);  // pageable: the call returns once it is staged
}

// The split stages: a pass over a part of the particles writes only theirs, and reads
// nothing that a pass of the same stage writes, so the parts sum as the whole does; the
// per-particle updates (which write what the passes read) run once the pass is whole.
void CudaBackend::viscosity_and_predict(double dt, StagePart part) {
  take_collided();
  if (!part_now(part, true)) return;
  if (part != StagePart::kRest) upload_dt(dt);
  launch_viscosity(args(part));
  finish_part(part, DeferredUpdate::kPredict, [&] { launch_predict(args(), dt_d_.get()); });
}

// On the list engine, where no halo reads the collided velocities before the density pass
// and that pass reads no velocities, the density pass computes the collision (the engine's
// collision_in_density; the gradient pass then takes the velocities) or takes the
// collision pass's velocities: a launch or two fewer a step.
void CudaBackend::collision(double, StagePart part) {
  if (!part_now(part, true)) return;
  const bool later =
      cfg_.engine == Engine::kList && part == StagePart::kAll && !halo_ && !k_.continuity;
  if (later && cfg_.collision_in_density) {
    collided_ = Collided::kToCompute;
    return;
  }
  launch_collision(args(part));
  if (later) {
    collided_ = Collided::kInAccel;
    return;
  }
  finish_part(part, DeferredUpdate::kCollision,
              [&] { launch_apply_collision(args(), dt_d_.get()); });
}

// The collision's velocities, where they were left to a pass that has not run: before
// the host reads the state (a halo through the host state among them), a sort or a step.
void CudaBackend::take_collided() {
  const Collided c = std::exchange(collided_, Collided::kApplied);
  if (c == Collided::kToCompute) launch_collision(args());
  if (c != Collided::kApplied) launch_apply_collision(args(), dt_d_.get());
}

// The continuity model's compression advances after the pass, and the pack carries the
// compression: that stage goes whole.
void CudaBackend::density_and_pressure(double dt, StagePart part) {
  if (!part_now(part, !k_.continuity)) return;
  // The step's dt is on the device since viscosity_and_predict (a graph's node copies it).
  const double* d_dt = dt > 0 ? dt_d_.get() : zero_dt_d_.get();
  CollisionInDensity with = CollisionInDensity::kNone;
  if (collided_ == Collided::kToCompute) {
    with = CollisionInDensity::kCompute;
    collided_ = Collided::kInGradient;
  } else if (collided_ == Collided::kInAccel) {
    with = CollisionInDensity::kTakeVelocities;
    collided_ = Collided::kApplied;
  }
  launch_number_density(args(part), d_dt, with);
  finish_part(part, DeferredUpdate::kNone, [&] {
    if (k_.continuity) launch_advance_compression(args(), d_dt);
  });
}

void CudaBackend::wall_pressure(StagePart part) {
  if (!part_now(part, true)) return;
  launch_wall_pressure(args(part), solids_move_ ? moving_d_.get() : nullptr);
  finish_part(part, DeferredUpdate::kNone, [] {});
}

void CudaBackend::smooth_output_pressure() {
  launch_smoothed_pressure(args());
}

// Where the gradient pass finds the least pressure itself, the step has no pass for it.
void CudaBackend::min_pressure() {
  if (!finds_least_pressure_in_gradient(cfg_)) launch_min_pressure(args());
}

// With shifting the positions move again after the corrector: that stage goes whole.
void CudaBackend::gradient_and_correct(double, StagePart part) {
  const bool then_collided = collided_ == Collided::kInGradient;
  if (then_collided)
    collided_ = Collided::kApplied;
  else
    take_collided();
  if (!part_now(part, !shifting_)) return;
  launch_pressure_gradient(args(part), then_collided);
  finish_part(part, DeferredUpdate::kCorrect, [&] {
    launch_correct(args(), dt_d_.get(), grid_.geometry(), search_.reference_positions(),
                   shifting_ ? StepReductions{} : reductions());
  });
}

void CudaBackend::shift() {
  const StageArgs a = args();
  launch_particle_shift(a);
  launch_apply_shift(a, grid_.geometry(), search_.reference_positions(), reductions());
}

// The correction (or shift) kernel has reduced the step's maxima into h_reductions_.
real CudaBackend::max_fluid_speed() {
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  active_ = long(host_.size()) - long(h_reductions_[2]);
  float max2[2] = {};
  static_assert(sizeof(float) == sizeof(unsigned int));
  std::memcpy(max2, h_reductions_, sizeof max2);
  max_displacement_ = std::sqrt(double(max2[1]));
  return real(std::sqrt(double(max2[0])));
}

void CudaBackend::plan_next_step(double dt, real max_speed) {
  search_.plan(max_displacement_, double(max_speed), dt);
}

StageGraph::Key CudaBackend::stages_key(int side) {
  StageGraph::Key key{arrays_[side].position.get(),
                      search_.list().entries(),
                      n(),
                      cfg_.block_size,
                      cfg_.list_batch,
                      launch_variant(cfg_),
                      timer_.enabled(),
                      search_.layout()};
  key.near_list = search_.list().near_entries();
  key.near_capacity = search_.list().near_capacity();
  return key;
}

// The MPI hooks run host code between stages, so with hooks the stages launch one by one.
void CudaBackend::run_stages(const std::function<void()>& stages, double dt, bool replayable) {
  if (!use_graphs_ || !replayable) return stages();
  ensure_list();  // builds synchronise, which a capture may not
  *h_dt_ = dt;    // the graph's first node copies it to the device
  graphs_[current_].launch(stages_key(current_), stream_, timer_, stages);
}

StageGraph::Key CudaBackend::segment_key() {
  StageGraph::Key key = stages_key(current_);
  key.halo = {sent_flags_d_.get(), slots_d_.sent.get(), slots_d_.sent_fluid.get(),
              sent_values_d_.get(), sent_values_h_.get()};
  key.halo_sizes = {long(slots_d_.sent.size()), long(slots_d_.sent_fluid.size()),
                    long(splits_now())};
  return key;
}

// Between the hooks' host waits the launches replay as graphs too. A halo rebuild changes
// the sizes, so the segments are captured again (updated in place where the nodes are the
// same) about once in every 17 steps of the dam break.
void CudaBackend::run_segment(int segment, double dt, const std::function<void()>& queue) {
  if (!use_graphs_) return queue();
  ensure_list();  // builds synchronise, which a capture may not
  auto& segments = segments_[current_];
  while (int(segments.size()) <= segment) segments.push_back(std::make_unique<Segment>());
  Segment& g = *segments[std::size_t(segment)];
  const long parts = split_parts_, uploads = dt_uploads_;
  const StageGraph::Key key = segment_key();
  if (g.uploads_dt) *h_dt_ = dt;  // the graph's copy reads it; the stream is past the last
  if (g.graph.launch(key, stream_, timer_, queue)) {
    g.parts = split_parts_ - parts;
    g.uploads_dt = dt_uploads_ != uploads;
  } else {
    split_parts_ += g.parts;
    ++replayed_segments_;
  }
}

std::string CudaBackend::host_steps_reason() const {
  static const bool supported = StepLoop::supported();
  if (timer_.enabled()) return "--profile-stages: stage events cannot be in a loop";
  if (!use_graphs_) return "--no-graphs";
  if (!steps_on_gpu_) return "--host-steps";
  if (!supported) return "no CUDA graph loops in this driver (12.4 needed)";
  return "";
}

// The loop stops where a rebuild is due; the next launch rebuilds first (StepLoop).
StepsRun CudaBackend::run_steps(const StepRun& run, const std::function<void()>& stages) {
  if (!(run.budget > 0 && run.time < run.until)) return {0, run.time, run.dt, real(0)};
  // A rebuild due now runs from the host: the first one gives the captured stages the
  // positions of a sort (the rebuild check's reference), which they bake in.
  sort_by_bucket();
  StepLoopState s;
  s.until = run.until;
  s.fault_speed = run.fault_speed;
  s.budget = run.budget;
  s.limits = run.limits;
  s.skin = search_.skin();
  s.keeps_order = keeps_order(cfg_);
  s.totals = reductions_d_.get() + StepReductions::kLast;
  s.step_dt = dt_d_.get();
  s.time = run.time;
  s.dt = run.dt;
  *h_dt_ = run.dt;
  dt_d_.upload(h_dt_, 1, stream_);
  StepLoop::Launches launches;
  launches.rebuild = [&](int from) {
    search_.launch_rebuild(arrays_[from], arrays_[sorted_side(from)], n(), cfg_, stream_);
  };
  launches.in_place = one_copy_;
  // Captured for the side given, as the host's launches would run there.
  launches.stages = [&](int side, const LoopEnd& end) {
    struct Restore {
      CudaBackend& b;
      int side;
      ~Restore() {
        b.current_ = side;
        b.dt_on_device_ = false;
        b.loop_end_ = {};
      }
    } restore{*this, current_};
    current_ = side;
    dt_on_device_ = true;
    loop_end_ = end;
    loop_end_taken_ = false;
    stages();
    return loop_end_taken_;
  };
  for (bool rebuild = false;;) {
    const int from = current_;
    s.side = from;
    if (rebuild) search_.prepare_rebuild(n(), cfg_);
    if (cfg_.engine == Engine::kList) s.fit = search_.list().fit();  // grown where it was short
    StepLoop::Key key{stages_key(rebuild ? sorted_side(from) : from),
                      rebuild ? search_.rebuild_key(arrays_[from], n(), cfg_) : StageGraph::Key{}};
    loop_.run(s, rebuild, key, stream_, launches);
    current_ = s.side;
    if (rebuild)
      search_.rebuilt_on_device(s.list_short != 0, arrays_[current_], n(), cfg_, stream_);
    s.list_short = 0;
    rebuild = s.due != 0;
    if (s.fault || s.steps >= s.budget || !(s.time < s.until)) break;
  }
  if (s.due) search_.request_rebuild();
  active_ = long(host_.size()) - long(s.inactive);
  max_displacement_ = s.displacement;
  return {long(s.steps), s.time, s.dt, s.speed};
}

void CudaBackend::neighbour_pass(Stage stage) {
  const StageArgs a = args();
  switch (stage) {
    case kViscosity:
      return launch_viscosity(a);
    case kCollision:
      return launch_collision(a);
    case kDensity:
      return launch_number_density(a, zero_dt_d_.get());
    case kMinPressure:
      return launch_min_pressure(a);
    case kGradient:
      return launch_pressure_gradient(a);
    case kShift:
      return launch_particle_shift(a);
    default:
      throw std::invalid_argument("neighbour_pass: not a neighbour stage");
  }
}

const ParticleSet& CudaBackend::host_particles() {
  take_collided();
  timer_.collect();
  arrays_[current_].download(host_, stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return host_;
}

std::shared_ptr<ParticleCopy> CudaBackend::copy_particles() {
  take_collided();
  timer_.collect();
  return output_.copy(arrays_[current_], host_.size(), stream_);
}

const std::vector<std::int64_t>& CudaBackend::local_ids() {
  ids_.resize(host_.size());
  arrays_[current_].id.download(ids_.data(), ids_.size(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return ids_;
}

void CudaBackend::set_halo_slots(const HaloSlots& s) {
  halo_ = true;
  const auto put = [&](DeviceBuffer<int>& d, const std::vector<int>& slots) {
    d.resize(slots.size());
    d.upload(slots.data(), slots.size(), stream_);
  };
  put(slots_d_.sent, s.sent);
  put(slots_d_.received, s.received);
  put(slots_d_.sent_fluid, s.sent_fluid);
  put(slots_d_.received_fluid, s.received_fluid);
  sent_flags_d_.resize(host_.size());
  if (host_.size() > 0)
    MPS_CUDA_CHECK(cudaMemsetAsync(sent_flags_d_.get(), 0, host_.size(), stream_));
  unsigned char* flags = sent_flags_d_.get();
  const int* slots = slots_d_.sent.get();
  launch_per_particle(int(s.sent.size()), stream_, "sent flags",
                      [=] __device__(int k) { flags[slots[k]] = 1; });
  flags_sort_ = search_.sort_count();
  const std::size_t widest = std::size_t(halo_width(HaloFields::kMotion));
  sent_values_d_.resize(widest * s.sent.size());
  received_values_d_.resize(widest * s.received.size());
  sent_values_h_.reserve(widest * s.sent.size());
  received_values_h_.reserve(widest * s.received.size());
}

// The pack and its copy to pinned memory (at the link's speed: a refresh is a few
// percent of the particles) are queued; the event after them is what MPI waits for,
// while whatever is queued behind them (a split stage's rest) runs on.
void CudaBackend::pack_halo_values(HaloFields fields, HaloMemory memory) {
  const DeviceBuffer<int>& slots = slots_d_.sent_for(fields);
  const int count = int(slots.size());
  const std::size_t n = std::size_t(count) * halo_width(fields);
  launch_pack_halo(device_view(), fields, {deferred_, k_.gravity, dt_d_.get()}, slots.get(), count,
                   sent_values_d_.get(), stream_);
  if (memory == HaloMemory::kHost && n > 0)
    MPS_CUDA_CHECK(cudaMemcpyAsync(sent_values_h_.get(), sent_values_d_.get(), n * sizeof(real),
                                   cudaMemcpyDeviceToHost, stream_));
  // Captured into a segment's graph (run_segment), the event must be a node of it.
  cudaStreamCaptureStatus capturing = cudaStreamCaptureStatusNone;
  MPS_CUDA_CHECK(cudaStreamIsCapturing(stream_, &capturing));
  MPS_CUDA_CHECK(cudaEventRecordWithFlags(packed_, stream_,
                                          capturing == cudaStreamCaptureStatusActive
                                              ? cudaEventRecordExternal
                                              : cudaEventRecordDefault));
  packed_memory_ = memory;
}

HaloBuffers CudaBackend::packed_halo_values() {
  MPS_CUDA_CHECK(cudaEventSynchronize(packed_));
  if (packed_memory_ == HaloMemory::kDevice)
    return {sent_values_d_.get(), received_values_d_.get()};
  return {sent_values_h_.get(), received_values_h_.get()};
}

// The upload from pinned memory is asynchronous: the stream reaches the next pack's
// event, which MPI waits for before it writes the buffer again, only after it.
void CudaBackend::unpack_halo_values(HaloFields fields, HaloMemory memory) {
  const DeviceBuffer<int>& slots = slots_d_.received_for(fields);
  const int count = int(slots.size());
  const std::size_t n = std::size_t(count) * halo_width(fields);
  if (memory == HaloMemory::kHost && n > 0)
    MPS_CUDA_CHECK(cudaMemcpyAsync(received_values_d_.get(), received_values_h_.get(),
                                   n * sizeof(real), cudaMemcpyHostToDevice, stream_));
  launch_unpack_halo(device_view(), fields, slots.get(), count, received_values_d_.get(), stream_);
}

const std::vector<Vec3>& CudaBackend::host_accel() {
  accel_d_.download(host_accel_.data(), host_accel_.size(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return host_accel_;
}

const std::vector<real>& CudaBackend::host_min_pressure() {
  min_pressure_d_.download(host_min_pressure_.data(), host_min_pressure_.size(), stream_);
  MPS_CUDA_CHECK(cudaStreamSynchronize(stream_));
  return host_min_pressure_;
}

}  // namespace cuda
}  // namespace mps

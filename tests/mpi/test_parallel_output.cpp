// Parallel HDF5 output (output.parallel_hdf5): a decomposed run whose ranks each write
// their own particles into one snapshot file holds the same particles (by id, every
// field bit for bit), attributes and XDMF index as the same run gathered to rank 0; its
// checkpoint restarts exactly as the gathered one does. Skipped, visibly, on a build
// whose HDF5 is serial (the case reader refuses the key there: tests/cpu/test_case.cpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>
#include <string>

#include "app/runner.hpp"
#include "io/hdf5_handle.hpp"
#include "mpi/mpi_world.hpp"
#include "mpi/parallel_hdf5.hpp"
#include "mpi_support.hpp"
#include "mps/io.hpp"

namespace fs = std::filesystem;

namespace mps::test {
namespace {

constexpr long kSteps = 40, kCheckpointEvery = 20;

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Every field in id order, whatever the file's order.
ParticleSet sorted_by_id(ParticleSet p) {
  p.sort_by_id();
  return p;
}

ParticleSet read_snapshot(const fs::path& file) {
  const h5::Handle f = h5::open_file(file.string());
  return sorted_by_id(h5::read_particles(f.get()));
}

// Bit for bit: the same run, only the output path differs.
void expect_same_particles(const ParticleSet& got, const ParticleSet& want) {
  ASSERT_EQ(got.size(), want.size());
  for_each_field(
      [&](const char* name, const auto& a, const auto& b) {
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])), 0) << name;
      },
      got, want);
}

RunOptions options(const fs::path& out, bool parallel) {
  RunOptions o;
  o.case_path = std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml";
  o.out_dir = out.string();
  o.overrides = {"output.interval=0.002",
                 std::string("output.parallel_hdf5=") + (parallel ? "true" : "false")};
  o.backend = BackendChoice::kCpu;
  o.solver.threads = 1;
  o.max_steps = kSteps;
  o.checkpoint_every_steps = kCheckpointEvery;
  o.quiet = true;
  o.overwrite = true;
  return o;
}

fs::path base_folder() {
  return fs::temp_directory_path() / ("mpsflow_phdf5_" + std::to_string(world_size()));
}

// Rank 0: the two folders hold the same snapshots, index and checkpoints.
void compare_outputs(const fs::path& parallel, const fs::path& gathered) {
  EXPECT_NE(read_text(parallel / "run.log")
                .find("snapshots parallel HDF5, " + std::to_string(world_size()) + " ranks"),
            std::string::npos);
  EXPECT_NE(read_text(gathered / "run.log")
                .find("snapshots gathered to rank 0 (output.parallel_hdf5 = false)"),
            std::string::npos);
  EXPECT_EQ(read_text(parallel / "particles.xmf"), read_text(gathered / "particles.xmf"));
  int snapshots = 0;
  for (char name[32];
       std::snprintf(name, sizeof name, "snap_%06d.h5", snapshots), fs::exists(gathered / name);
       ++snapshots) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::exists(parallel / name));
    expect_same_particles(read_snapshot(parallel / name), read_snapshot(gathered / name));
    const h5::Handle a = h5::open_file((parallel / name).string());
    const h5::Handle b = h5::open_file((gathered / name).string());
    for (const char* attr : {"time", "dt"})
      EXPECT_EQ(h5::read_attribute<double>(a.get(), attr),
                h5::read_attribute<double>(b.get(), attr));
    EXPECT_EQ(h5::read_attribute<std::int64_t>(a.get(), "step"),
              h5::read_attribute<std::int64_t>(b.get(), "step"));
    EXPECT_EQ(h5::read_attribute<int>(a.get(), "dim"), h5::read_attribute<int>(b.get(), "dim"));
  }
  EXPECT_GE(snapshots, 3);
  for (long step : {kCheckpointEvery, kSteps}) {
    char name[64];
    std::snprintf(name, sizeof name, "checkpoint_%010ld.h5", step);
    SCOPED_TRACE(name);
    ParticleSet p, q;
    CheckpointState sp, sq;
    read_checkpoint((parallel / name).string(), p, sp);
    read_checkpoint((gathered / name).string(), q, sq);
    expect_same_particles(sorted_by_id(p), q);
    EXPECT_EQ(sp.step, sq.step);
    EXPECT_EQ(sp.time, sq.time);
    EXPECT_EQ(sp.dt, sq.dt);
    EXPECT_EQ(sp.next_output_time, sq.next_output_time);
    EXPECT_EQ(sp.snapshot_index, sq.snapshot_index);
    EXPECT_EQ(sp.n0_density, sq.n0_density);
    EXPECT_EQ(sp.case_path, sq.case_path);
    EXPECT_NE(sp.case_text.find("output.parallel_hdf5=true"), std::string::npos);
  }
}

TEST(ParallelOutput, SnapshotsHoldTheGatheredParticles) {
  if (!kHaveParallelHdf5) GTEST_SKIP() << "this build's HDF5 is serial: snapshots are gathered";
  const fs::path gathered = base_folder() / "gathered", parallel = base_folder() / "parallel";
  MpiWorld world(MPI_COMM_WORLD);
  ASSERT_EQ(run_case(options(gathered, false), world), 0);
  ASSERT_EQ(run_case(options(parallel, true), world), 0);
  if (world_rank() == 0) compare_outputs(parallel, gathered);
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) fs::remove_all(base_folder());
}

// Each rank takes its share of a restart in id order, so the rank blocks of a parallel
// checkpoint continue exactly as the sorted gathered one.
TEST(ParallelOutput, ParallelCheckpointRestartsAsTheGatheredOne) {
  if (!kHaveParallelHdf5) GTEST_SKIP() << "this build's HDF5 is serial: checkpoints are gathered";
  const fs::path base = base_folder();
  MpiWorld world(MPI_COMM_WORLD);
  for (const char* path : {"gathered", "parallel"}) {
    RunOptions o = options(base / path, std::string(path) == "parallel");
    o.max_steps = kCheckpointEvery;
    ASSERT_EQ(run_case(o, world), 0);
    RunOptions again = options(base / (std::string(path) + "_restart"), false);
    again.case_path.clear();
    again.overrides.clear();
    again.restart = (base / path / "checkpoint_0000000020.h5").string();
    ASSERT_EQ(run_case(again, world), 0);
  }
  if (world_rank() == 0) {
    ParticleSet p, q;
    CheckpointState sp, sq;
    read_checkpoint((base / "parallel_restart" / "checkpoint_0000000040.h5").string(), p, sp);
    read_checkpoint((base / "gathered_restart" / "checkpoint_0000000040.h5").string(), q, sq);
    EXPECT_EQ(sp.step, kSteps);
    expect_same_particles(sorted_by_id(p), sorted_by_id(q));
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) fs::remove_all(base);
}

// The cost of one snapshot of N particles per rank (MPS_BENCH_PARTICLES, default 50000)
// both ways, printed for docs/scaling.md: gathered = the gather to rank 0, then its
// serial write (which a run overlaps with the next steps on a thread); parallel = every
// rank writing its own rows (the ranks wait for it). Both files must hold the same
// particles.
TEST(ParallelOutput, WriteTimesGatheredAndParallel) {
#ifndef MPS_HAVE_PARALLEL_HDF5
  GTEST_SKIP() << "this build's HDF5 is serial: snapshots are gathered";
#else
  const char* env = std::getenv("MPS_BENCH_PARTICLES");
  const std::size_t n = env ? std::strtoul(env, nullptr, 10) : 50000;
  ParticleSet mine;
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<real>(i);
    mine.add({k, real(world_rank()), 0}, {0, k, 0}, kFluid);
    mine.id[i] = std::int64_t(i) * world_size() + world_rank();
    mine.pressure[i] = k;
  }
  const fs::path base = base_folder() / "bench";
  const ParallelFileShare share(MPI_COMM_WORLD);
  SnapshotWriter parallel((base / "parallel").string(), 2, 0, &share);
  std::unique_ptr<SnapshotWriter> gathered;
  if (world_rank() == 0)
    gathered = std::make_unique<SnapshotWriter>((base / "gathered").string(), 2);
  using Clock = std::chrono::steady_clock;
  constexpr int kRepeats = 3;
  double gather_seconds = 0, write_seconds = 0, parallel_seconds = 0;
  const auto since = [](Clock::time_point t0) {
    MPI_Barrier(MPI_COMM_WORLD);
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  for (int k = 0; k < kRepeats; ++k) {
    MPI_Barrier(MPI_COMM_WORLD);
    auto t0 = Clock::now();
    const ParticleSet all = gather_particles(MPI_COMM_WORLD, mine);
    gather_seconds += since(t0);
    t0 = Clock::now();
    if (gathered) gathered->write(all, {double(k), k, 1e-4});
    write_seconds += since(t0);
    t0 = Clock::now();
    parallel.write(mine, {double(k), k, 1e-4});
    parallel_seconds += since(t0);
  }
  if (world_rank() == 0) {
    expect_same_particles(read_snapshot(base / "parallel" / "snap_000002.h5"),
                          read_snapshot(base / "gathered" / "snap_000002.h5"));
    EXPECT_EQ(read_text(base / "parallel" / "particles.xmf"),
              read_text(base / "gathered" / "particles.xmf"));
    std::printf(
        "snapshot of %zu particles on %d ranks: gather %.1f ms + rank 0 writes %.1f ms; "
        "parallel HDF5 %.1f ms (mean of %d)\n",
        n * world_size(), world_size(), 1e3 * gather_seconds / kRepeats,
        1e3 * write_seconds / kRepeats, 1e3 * parallel_seconds / kRepeats, kRepeats);
    fs::remove_all(base);
  }
  MPI_Barrier(MPI_COMM_WORLD);
#endif
}

}  // namespace
}  // namespace mps::test

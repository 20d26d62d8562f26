// A checkpoint written by some ranks restarts on any number of ranks (the one run
// driver, app/runner.hpp): 2 ranks write it at step 150, then all ranks of the world
// (2, 3 or 4) and a single rank each continue it to step 300, and both match the
// uninterrupted single-rank run within the rank-equivalence tolerance. The case names
// parallel.decomposition = "bisection" (--set), which the restart keeps: the boxes of
// the bisection are placed anew for the new rank count; one rank says in run.log that
// the key has no effect there.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "app/runner.hpp"
#include "mpi/mpi_world.hpp"
#include "mpi_support.hpp"
#include "mps/io.hpp"

namespace fs = std::filesystem;

namespace mps::test {
namespace {

constexpr long kCheckpointStep = 150, kEndStep = 300;

RunOptions options(const std::string& out) {
  RunOptions o;
  o.out_dir = out;
  o.backend = BackendChoice::kCpu;
  o.solver.threads = 1;
  o.checkpoint_every_steps = kCheckpointStep;
  o.quiet = true;
  o.overwrite = true;
  return o;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

ParticleSet read_state(const fs::path& checkpoint) {
  ParticleSet p;
  CheckpointState st;
  read_checkpoint(checkpoint.string(), p, st);
  EXPECT_EQ(st.step, kEndStep);
  return by_id(p);
}

TEST(RestartRanks, TwoRankCheckpointContinuesOnAnyRankCount) {
  const std::string case_path = std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml";
  const fs::path base =
      fs::temp_directory_path() / ("mpsflow_restart_" + std::to_string(world_size()));
  const fs::path first = base / "two_ranks", many = base / "all_ranks", one = base / "one_rank";
  const fs::path checkpoint = first / "checkpoint_0000000150.h5";

  // Ranks 0 and 1 write the checkpoint; the others wait.
  MPI_Comm pair = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() < 2 ? 0 : MPI_UNDEFINED, world_rank(), &pair);
  if (pair != MPI_COMM_NULL) {
    RunOptions o = options(first.string());
    o.case_path = case_path;
    o.overrides = {"parallel.decomposition=\"bisection\""};
    o.max_steps = kCheckpointStep;
    MpiWorld two(pair);
    EXPECT_EQ(run_case(o, two), 0);
    MPI_Comm_free(&pair);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  ASSERT_TRUE(fs::exists(checkpoint));

  RunOptions o = options(many.string());
  o.restart = checkpoint.string();
  o.max_steps = kEndStep;
  MpiWorld all(MPI_COMM_WORLD);
  EXPECT_EQ(run_case(o, all), 0);
  if (world_rank() != 0) return;
  EXPECT_NE(read_text(many / "run.log").find("parts     bisection, boxes ["), std::string::npos);

  o.out_dir = one.string();
  EXPECT_EQ(run_case(o), 0);
  EXPECT_NE(
      read_text(one / "run.log")
          .find("ranks     1: parallel.decomposition = \"bisection\" has no effect on one rank"),
      std::string::npos);

  const Case c = load_case(case_path);
  const ParticleSet want = run_single(c, kEndStep);
  for (const fs::path& dir : {many, one}) {
    SCOPED_TRACE(dir.string());
    const ParticleSet got = read_state(dir / "checkpoint_0000000300.h5");
    expect_ids_complete(got, c.particles.size());
    const Difference diff = compare(got, want);
    EXPECT_EQ(diff.type_mismatches, 0);
    // As the rank-equivalence tests: rounding only (the sums run in another order).
    EXPECT_LE(diff.max_position, 1e-3 * c.physics.l0);
    std::printf("restart of a 2-rank checkpoint on %s: largest position difference %.3g l0\n",
                dir == one ? "1 rank" : (std::to_string(world_size()) + " ranks").c_str(),
                diff.max_position / c.physics.l0);
  }
  fs::remove_all(base);
}

}  // namespace
}  // namespace mps::test

// A snapshot's copy leaves the GPU on a side stream while the solver steps on (issue
// 12, output off the critical path): what arrives must be the state at the step the
// copy was taken, bit for bit, however many steps, sorts and copies come after.
#include <gtest/gtest.h>

#include <future>
#include <memory>
#include <string>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

using testing::field_difference;

class CudaOutputCopy : public testing::GpuTest {};

TEST_F(CudaOutputCopy, CopyIsTheStateWhenTakenWhileTheSolverStepsOn) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  auto s = make_solver(Backend::kCuda, c, SolverOptions{});
  for (int k = 0; k < 20; ++k) s->step();
  s->update_output_fields();
  const ParticleSet first_state = s->host_particles();
  std::shared_ptr<ParticleCopy> first = s->copy_particles();
  const long sorts = s->rebuild_count();
  for (int k = 0; k < 200; ++k) s->step();
  EXPECT_GT(s->rebuild_count(), sorts) << "no sort between the copy and its check";
  // A second copy while the first is held goes to another host set.
  s->update_output_fields();
  const ParticleSet second_state = s->host_particles();
  std::shared_ptr<ParticleCopy> second = s->copy_particles();
  for (int k = 0; k < 50; ++k) s->step();
  // get() from another thread, as the snapshot writer calls it.
  auto got = std::async(std::launch::async, [&] { return first->get(); });
  EXPECT_EQ(field_difference(*got.get(), first_state), "");
  EXPECT_EQ(field_difference(*second->get(), second_state), "");
  EXPECT_EQ(field_difference(*first->get(), first_state), "") << "the first copy was overwritten";
  // Once both are dropped their host sets serve again, with the same result.
  first.reset();
  second.reset();
  s->update_output_fields();
  const ParticleSet third_state = s->host_particles();
  const std::shared_ptr<ParticleCopy> third = s->copy_particles();
  EXPECT_EQ(field_difference(*third->get(), third_state), "");
}

}  // namespace
}  // namespace mps

// The bucket skin a run takes (physics_for): the case's where it sets one, else the
// engine's, which for the GPU default depends on the particle count (small_case_skin).
#include <gtest/gtest.h>

#include "mps/params.hpp"
#include "solver/engine_table.hpp"

namespace mps {
namespace {

TEST(EngineSkin, GpuDefaultTakesTheSmallCasesSkinBelowTheirSize) {
  const EngineEntry& e = find_engine(Backend::kCuda, "");
  ASSERT_GT(e.small_case_skin, e.bucket_skin);
  const PhysicsParams none;  // no time.bucket_skin in the case
  EXPECT_EQ(physics_for(Backend::kCuda, {}, none, kSmallCaseParticles - 1).bucket_skin,
            e.small_case_skin);
  EXPECT_EQ(physics_for(Backend::kCuda, {}, none, kSmallCaseParticles).bucket_skin, e.bucket_skin);
}

TEST(EngineSkin, TheCasesSkinWinsAtAnySize) {
  PhysicsParams given;
  given.bucket_skin = 0.15;
  given.bucket_skin_given = true;
  for (long n : {1000L, kSmallCaseParticles, 10 * kSmallCaseParticles}) {
    EXPECT_EQ(physics_for(Backend::kCuda, {}, given, n).bucket_skin, 0.15);
    EXPECT_EQ(physics_for(Backend::kCpu, {}, given, n).bucket_skin, 0.15);
  }
}

TEST(EngineSkin, EnginesWithoutASkinKeepTheCasesDefault) {
  const PhysicsParams none;
  SolverOptions thread;
  thread.engine = "thread";  // sorts every step: no skin of its own
  ASSERT_EQ(find_engine(Backend::kCuda, "thread").bucket_skin, 0);
  EXPECT_EQ(physics_for(Backend::kCuda, thread, none, 1000).bucket_skin, none.bucket_skin);
  EXPECT_EQ(physics_for(Backend::kCpu, {}, none, 1000).bucket_skin, none.bucket_skin);
}

}  // namespace
}  // namespace mps

// Faults through the real binary: an unstable run stops at the step that blew up, names
// particles and a likely cause, and leaves last_good.h5 for --restart; particles leaving
// the domain are counted per face.
#include "mps/io.hpp"
#include "test_run_support.hpp"

namespace mps::test {
namespace {

const std::string kCase = kCases + "/dambreak_2d.toml";
using RunFaults = RunTest;

TEST_F(RunFaults, ExplodingRunStopsAndWritesTheLastGoodState) {
  // dt = 0.001 s is 3 times the acoustic limit l0 / c: the speed explodes within 4 steps.
  const Result r = mpsflow("run '" + kCase +
                           "' --quiet --threads 1 --out run --set time.dt=0.001 "
                           "--checkpoint-every 2");
  ASSERT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("step 4 (t = 0.004 s)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("exceeds the sound speed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fastest particles: id "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Likely cause: dt too large"), std::string::npos) << r.err;
  EXPECT_NE(slurp(dir_ / "run" / "run.log").find("outcome   fault: step 4"), std::string::npos);

  ParticleSet p;
  CheckpointState st;
  read_checkpoint((dir_ / "run" / "last_good.h5").string(), p, st);
  EXPECT_EQ(st.step, 2);  // the newest checkpoint before the fault
  // The last good state continues with a stable time step (step 3 would be too late:
  // its pressures have already blown up, though its speeds are still below c).
  const Result again = mpsflow(
      "run --restart run/last_good.h5 --quiet --threads 1 --steps 40 "
      "--set time.dt=0");
  EXPECT_EQ(again.code, 0) << again.err;
}

TEST_F(RunFaults, TooLowSoundSpeedIsAFault) {
  const Result r = mpsflow("run '" + kCase +
                           "' --quiet --threads 1 --out run --set physics.sound_speed=0.5 "
                           "--set time.dt=0.01");
  ASSERT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("raise physics.sound_speed"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "run" / "last_good.h5"));
}

TEST_F(RunFaults, ParticlesLeavingTheDomainAreReportedPerFace) {
  // Water thrown upwards at 3 m/s through a lid just above the tank (y max 0.3 m).
  const Result r = mpsflow("run '" + kCase +
                           "' --threads 1 --out run --steps 800 --set 'domain.max=[0.62,0.3]' "
                           "--set 'fluid.velocity=[0,3]'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("particles left the domain (y max "), std::string::npos) << r.out;
  EXPECT_NE(slurp(dir_ / "run" / "run.log").find("particles left the domain (y max "),
            std::string::npos);
}

}  // namespace
}  // namespace mps::test

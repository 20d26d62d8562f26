// Bad input through the real binary: every class of error names where and what, exits
// non-zero and writes nothing; an existing run is never replaced without --overwrite.
#include "test_run_support.hpp"

namespace mps::test {
namespace {

const std::string kCase = kCases + "/dambreak_2d.toml";

class RunBadInput : public RunTest {
 protected:
  // The case file with one line replaced, written into the scratch folder.
  std::string edited_case(const std::string& from, const std::string& to) const {
    std::string text = slurp(kCase);
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const fs::path path = dir_ / "bad.toml";
    std::ofstream(path) << text;
    return path.string();
  }
  // Runs ARGS, expects exit code CODE and MESSAGE on stderr, and no output folder.
  void expect_refused(const std::string& args, int code, const std::string& message) const {
    const Result r = mpsflow("run " + args + " --quiet --out refused");
    EXPECT_EQ(r.code, code) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << "stderr: " << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "refused")) << "an output folder was created";
    EXPECT_FALSE(fs::exists(dir_ / "out")) << "the default output folder was created";
  }
};

TEST_F(RunBadInput, UnknownKeyNamesFileLineAndKey) {
  edited_case("viscosity = 1e-6", "viscosity = 1e-6\ncolour = 1");
  expect_refused("bad.toml", 2, "bad.toml:18: key 'physics.colour': unknown key");
}

TEST_F(RunBadInput, WrongTypeNamesFileLineAndKey) {
  edited_case("sound_speed = 15.0", "sound_speed = \"fast\"");
  expect_refused("bad.toml", 2, "bad.toml:18: key 'physics.sound_speed': must be a number");
}

TEST_F(RunBadInput, OutOfRangeOverride) {
  expect_refused("'" + kCase + "' --set physics.sound_speed=-1", 2,
                 "--set 'physics.sound_speed=-1': key 'physics.sound_speed': must be > 0");
}

TEST_F(RunBadInput, FluidOutsideTheTank) {
  expect_refused("'" + kCase + "' --set 'fluid.size=[0.7,0.1]'", 2,
                 "key 'fluid.size': fluid block outside the tank interior");
}

TEST_F(RunBadInput, TooManyParticles) {
  expect_refused("'" + kCase + "' --set particles.spacing=0.00001", 2,
                 "key 'particles.spacing': 185639019 particles need");
}

TEST_F(RunBadInput, UsageErrors) {
  expect_refused("'" + kCase + "' --checkpoint-every 0", 1, "--checkpoint-every must be > 0");
  expect_refused("'" + kCase + "' --steps x", 1, "--steps expects an integer, got 'x'");
  expect_refused("'" + kCase + "' --restart c.h5", 1, "give a CASE file or --restart");
  expect_refused("'" + kCase + "' --colour", 1, "unknown option '--colour'");
}

TEST_F(RunBadInput, ExistingRunIsNotOverwritten) {
  ASSERT_EQ(mpsflow("run '" + kCase + "' --quiet --steps 2 --threads 1").code, 0);
  const fs::path snap = dir_ / "out" / "dambreak_2d" / "snap_000001.h5";
  ASSERT_TRUE(fs::exists(snap));
  const auto written = fs::last_write_time(snap);
  const Result r = mpsflow("run '" + kCase + "' --quiet --steps 4 --threads 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("already holds a run; pass --overwrite"), std::string::npos) << r.err;
  EXPECT_EQ(fs::last_write_time(snap), written);
  EXPECT_EQ(mpsflow("run '" + kCase + "' --quiet --steps 4 --threads 1 --overwrite").code, 0);
  EXPECT_NE(fs::last_write_time(snap), written);
}

TEST_F(RunBadInput, BadRestartFilesAreRefused) {
  expect_refused("--restart missing.h5", 2, "checkpoint 'missing.h5': no such file");
  expect_refused("--restart '" + kCase + "'", 2, "not an HDF5 file");
  // A truncated checkpoint, and an HDF5 file that is not a checkpoint (a snapshot).
  ASSERT_EQ(mpsflow("run '" + kCase +
                    "' --quiet --steps 4 --threads 1 --checkpoint-every 4 "
                    "--out good")
                .code,
            0);
  const fs::path checkpoint = dir_ / "good" / "checkpoint_0000000004.h5";
  const std::string bytes = slurp(checkpoint);
  std::ofstream(dir_ / "cut.h5", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  expect_refused("--restart cut.h5", 2, "checkpoint 'cut.h5': ");
  expect_refused("--restart good/snap_000000.h5", 2, "not an mpsflow checkpoint");
  // Refused in place too: the run's own folder gains nothing.
  const auto before = files_with_prefix(dir_ / "good", "");
  fs::copy_file(dir_ / "cut.h5", dir_ / "good" / "cut.h5");
  const Result r = mpsflow("run --restart good/cut.h5 --quiet");
  EXPECT_EQ(r.code, 2);
  fs::remove(dir_ / "good" / "cut.h5");
  EXPECT_EQ(files_with_prefix(dir_ / "good", ""), before);
}

}  // namespace
}  // namespace mps::test

// Helpers for the tests that drive the real mpsflow binary: a scratch folder per test,
// a command runner capturing the exit code and output, and snapshot comparison.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/hdf5_handle.hpp"

namespace mps::test {

namespace fs = std::filesystem;

inline const std::string kBinary = MPS_BINARY_DIR "/mpsflow";
inline const std::string kCases = MPS_SOURCE_DIR "/cases";

struct Result {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh folder per test (removed afterwards) holding the runs' output folders.
class RunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("mps_run_" + std::string(info->test_suite_name()) + "_" +
                                        info->name() + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  // Runs `mpsflow ARGS` in the scratch folder; stdout and stderr are captured.
  Result mpsflow(const std::string& args) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd = "cd '" + dir_.string() + "' && '" + kBinary + "' " + args + " >'" +
                            out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    Result r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }
  fs::path dir_;
};

// Starts `mpsflow ARGS` in DIR without waiting (output discarded); see exit_code().
inline pid_t spawn(const fs::path& dir, const std::vector<std::string>& args) {
  std::vector<char*> argv{const_cast<char*>(kBinary.c_str())};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::fflush(nullptr);  // the child must not inherit unwritten output
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(dir.c_str()) != 0 || !std::freopen("/dev/null", "w", stdout) ||
        !std::freopen("/dev/null", "w", stderr))
      _exit(126);
    execv(kBinary.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// The exit code of a spawned run; 128 + N when signal N ended it.
inline int exit_code(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

inline std::vector<fs::path> files_with_prefix(const fs::path& dir, const std::string& prefix) {
  std::vector<fs::path> found;
  if (!fs::is_directory(dir)) return found;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && e.path().extension() == ".h5") found.push_back(e.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

// The raw bytes of a dataset, for bitwise comparison.
inline std::vector<char> dataset_bytes(const fs::path& file, const std::string& name) {
  const h5::Handle f = h5::open_file(file.string());
  std::size_t n = 1;
  for (hsize_t d : h5::dataset_shape(f.get(), name)) n *= static_cast<std::size_t>(d);
  std::vector<real> values(n);
  h5::read_dataset<real>(f.get(), name, values.data(), n);
  const char* bytes = reinterpret_cast<const char*>(values.data());
  return {bytes, bytes + n * sizeof(real)};
}

inline void expect_same_state(const fs::path& a, const fs::path& b) {
  for (const char* name : {"position", "velocity", "pressure"})
    EXPECT_TRUE(dataset_bytes(a, name) == dataset_bytes(b, name))
        << name << " differs between " << a << " and " << b;
}

// <Grid> entries of particles.xmf that name a snapshot file.
inline int xdmf_entries(const fs::path& dir) {
  const std::string text = slurp(dir / "particles.xmf");
  int n = 0;
  for (std::size_t at = text.find("<Grid Name=\"snap_"); at != std::string::npos;
       at = text.find("<Grid Name=\"snap_", at + 1))
    ++n;
  return n;
}

}  // namespace mps::test

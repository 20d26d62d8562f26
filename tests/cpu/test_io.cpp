// Snapshot and checkpoint I/O: values, shapes, types and attributes read back with the
// HDF5 C API; XDMF index contents; bit-exact checkpoints; refusal of bad checkpoints.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>

#include "io/hdf5_handle.hpp"
#include "mps/io.hpp"

namespace mps {
namespace {

namespace fs = std::filesystem;

// A fresh folder per test, removed afterwards.
class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("mps_test_io_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    seed_ = std::random_device{}();
    std::printf("seed %u\n", seed_);
    rng_.seed(seed_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  ParticleSet random_particles() {
    std::uniform_int_distribution<std::size_t> count(1, 3000);
    std::uniform_real_distribution<real> value(-10, 10);
    std::uniform_int_distribution<int> kind(-1, 2);
    std::uniform_int_distribution<std::int64_t> id(0, std::int64_t{1} << 40);
    ParticleSet p;
    const std::size_t n = count(rng_);
    std::printf("N = %zu\n", n);
    for (std::size_t i = 0; i < n; ++i) {
      p.add({value(rng_), value(rng_), value(rng_)}, {value(rng_), value(rng_), value(rng_)},
            static_cast<std::int8_t>(kind(rng_)));
      p.pressure.back() = value(rng_);
      p.number_density.back() = value(rng_);
      p.id.back() = id(rng_);
    }
    return p;
  }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
  unsigned seed_ = 0;
  std::mt19937_64 rng_;
};

std::vector<hsize_t> shape_of(hid_t file, const char* name) {
  return h5::dataset_shape(file, name);
}

// The stored type must be exactly the expected class and size, not merely convertible.
void expect_type(hid_t file, const char* name, H5T_class_t cls, std::size_t size) {
  const h5::Handle set = h5::open_dataset(file, name);
  const h5::Handle type(H5Dget_type(set.get()), H5Tclose);
  ASSERT_GE(type.get(), 0);
  EXPECT_EQ(H5Tget_class(type.get()), cls) << name;
  EXPECT_EQ(H5Tget_size(type.get()), size) << name;
}

template <class T>
std::vector<T> read_all(hid_t file, const char* name, std::size_t count) {
  std::vector<T> v(count);
  h5::read_dataset<T>(file, name, v.data(), count);
  return v;
}

template <class T, class U>
void expect_same_bytes(const std::vector<T>& got, const std::vector<U>& want, const char* what) {
  ASSERT_EQ(got.size() * sizeof(T), want.size() * sizeof(U)) << what;
  EXPECT_EQ(std::memcmp(got.data(), want.data(), got.size() * sizeof(T)), 0) << what;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

bool has_tmp_file(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".tmp") return true;
  }
  return false;
}

TEST_F(IoTest, SnapshotRoundTrip) {
  const ParticleSet p = random_particles();
  const std::size_t n = p.size();
  SnapshotWriter writer(dir_.string(), 3);
  const SnapshotInfo info{0.125, 42, 1e-4};
  const std::string file = writer.write(p, info);
  EXPECT_EQ(file, path("snap_000000.h5"));
  EXPECT_EQ(writer.count(), 1);
  EXPECT_FALSE(has_tmp_file(dir_));

  const h5::Handle h = h5::open_file(file);
  const hid_t f = h.get();
  EXPECT_EQ(shape_of(f, "position"), (std::vector<hsize_t>{n, 3}));
  EXPECT_EQ(shape_of(f, "velocity"), (std::vector<hsize_t>{n, 3}));
  for (const char* name : {"pressure", "number_density", "type", "id"}) {
    EXPECT_EQ(shape_of(f, name), std::vector<hsize_t>{n}) << name;
  }
  expect_type(f, "position", H5T_FLOAT, sizeof(real));
  expect_type(f, "velocity", H5T_FLOAT, sizeof(real));
  expect_type(f, "pressure", H5T_FLOAT, sizeof(real));
  expect_type(f, "number_density", H5T_FLOAT, sizeof(real));
  expect_type(f, "type", H5T_INTEGER, 1);
  expect_type(f, "id", H5T_INTEGER, 8);

  expect_same_bytes(read_all<real>(f, "position", 3 * n), p.position, "position");
  expect_same_bytes(read_all<real>(f, "velocity", 3 * n), p.velocity, "velocity");
  expect_same_bytes(read_all<real>(f, "pressure", n), p.pressure, "pressure");
  expect_same_bytes(read_all<real>(f, "number_density", n), p.number_density, "density");
  EXPECT_EQ(read_all<std::int8_t>(f, "type", n), p.type);
  EXPECT_EQ(read_all<std::int64_t>(f, "id", n), p.id);

  EXPECT_EQ(h5::read_attribute<double>(f, "time"), info.time);
  EXPECT_EQ(h5::read_attribute<std::int64_t>(f, "step"), info.step);
  EXPECT_EQ(h5::read_attribute<double>(f, "dt"), info.dt);
  EXPECT_EQ(h5::read_attribute<int>(f, "dim"), 3);
}

TEST_F(IoTest, XdmfListsEverySnapshot) {
  std::vector<std::size_t> sizes;
  {
    SnapshotWriter writer(dir_.string(), 2);
    for (int i = 0; i < 3; ++i) {
      const ParticleSet p = random_particles();
      sizes.push_back(p.size());
      writer.write(p, {0.5 * i, 10L * i, 1e-3});
    }
  }
  // A restart continues the folder: the new writer must still index the first three.
  SnapshotWriter restarted(dir_.string(), 2, 3);
  const ParticleSet p = random_particles();
  sizes.push_back(p.size());
  restarted.write(p, {1.5, 30, 1e-3});
  EXPECT_FALSE(has_tmp_file(dir_));

  const std::string xmf = read_text(path("particles.xmf"));
  EXPECT_NE(xmf.find("CollectionType=\"Temporal\""), std::string::npos);
  const char* times[] = {"0", "0.5", "1", "1.5"};
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    char file[32];
    std::snprintf(file, sizeof file, "snap_%06zu.h5", i);
    SCOPED_TRACE(file);
    const std::size_t grid = xmf.find(std::string("<Grid Name=\"") + file + "\"");
    ASSERT_NE(grid, std::string::npos);
    const std::size_t end = xmf.find("</Grid>", grid);
    const std::string block = xmf.substr(grid, end - grid);
    EXPECT_NE(block.find(std::string("<Time Value=\"") + times[i] + "\"/>"), std::string::npos);
    const std::string n = std::to_string(sizes[i]);
    EXPECT_NE(block.find("NumberOfElements=\"" + n + "\""), std::string::npos);
    EXPECT_NE(block.find("Dimensions=\"" + n + " 3\""), std::string::npos);
    EXPECT_NE(block.find(std::string(file) + ":/position"), std::string::npos);
    for (const char* name : {"velocity", "pressure", "number_density", "type", "id"}) {
      EXPECT_NE(block.find(std::string("Name=\"") + name + "\""), std::string::npos) << name;
    }
  }
}

CheckpointState sample_state() {
  CheckpointState s;
  s.step = 123456;
  s.time = 0.1 + 0.2;  // not exactly representable: catches any rounding
  s.dt = 1.0 / 3.0;
  s.next_output_time = 0.35;
  s.snapshot_index = 7;
  s.n0_density = 6.123456789;
  s.n0_gradient = 5.5;
  s.n0_laplacian = 7.25;
  s.lambda0 = 0.987654321;
  s.case_text = "[case]\nname = \"dam\"\n# ünïcode and \"quotes\"\n";
  s.case_path = "cases/dam_break_2d.toml";
  return s;
}

TEST_F(IoTest, CheckpointRoundTripIsBitExact) {
  fs::create_directories(dir_);
  const ParticleSet p = random_particles();
  const CheckpointState s = sample_state();
  const std::string file = path("restart.h5");
  write_checkpoint(file, p, s);
  EXPECT_FALSE(has_tmp_file(dir_));

  ParticleSet q;
  CheckpointState t;
  read_checkpoint(file, q, t);
  expect_same_bytes(q.position, p.position, "position");
  expect_same_bytes(q.velocity, p.velocity, "velocity");
  expect_same_bytes(q.pressure, p.pressure, "pressure");
  expect_same_bytes(q.number_density, p.number_density, "number_density");
  expect_same_bytes(q.type, p.type, "type");
  expect_same_bytes(q.id, p.id, "id");
  EXPECT_EQ(t.step, s.step);
  for (auto m : {&CheckpointState::time, &CheckpointState::dt, &CheckpointState::next_output_time,
                 &CheckpointState::n0_density, &CheckpointState::n0_gradient,
                 &CheckpointState::n0_laplacian, &CheckpointState::lambda0}) {
    EXPECT_EQ(std::memcmp(&(t.*m), &(s.*m), sizeof(double)), 0);
  }
  EXPECT_EQ(t.snapshot_index, s.snapshot_index);
  EXPECT_EQ(t.case_text, s.case_text);
  EXPECT_EQ(t.case_path, s.case_path);
}

TEST_F(IoTest, EmptyCheckpointRoundTrip) {
  fs::create_directories(dir_);
  const std::string file = path("empty.h5");
  write_checkpoint(file, ParticleSet{}, CheckpointState{});
  ParticleSet q = random_particles();
  CheckpointState t;
  read_checkpoint(file, q, t);
  EXPECT_EQ(q.size(), 0u);
  EXPECT_TRUE(t.case_text.empty());
}

// read_checkpoint must throw IoError naming the file, and leave the outputs untouched.
void expect_refused(const std::string& file, const std::string& reason) {
  ParticleSet p;
  p.add({1, 2, 3}, {}, kFluid);
  CheckpointState s;
  s.step = 99;
  try {
    read_checkpoint(file, p, s);
    ADD_FAILURE() << "accepted " << reason;
  } catch (const IoError& e) {
    const std::string msg = e.what();
    std::printf("%s: %s\n", reason.c_str(), msg.c_str());
    EXPECT_NE(msg.find("checkpoint '" + file + "': "), std::string::npos) << msg;
  }
  EXPECT_EQ(p.size(), 1u);
  EXPECT_EQ(s.step, 99);
}

// Opens a valid checkpoint for editing so a test can damage one aspect of it.
h5::Handle open_for_edit(const std::string& file) {
  return h5::Handle(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
}

TEST_F(IoTest, BadCheckpointsAreRefused) {
  fs::create_directories(dir_);
  const ParticleSet p = random_particles();
  const std::string good = path("good.h5");
  write_checkpoint(good, p, sample_state());

  expect_refused(path("missing.h5"), "missing");

  const std::string text = path("text.h5");
  std::ofstream(text) << "this is not HDF5\n";
  expect_refused(text, "not HDF5");

  const std::string truncated = path("truncated.h5");
  fs::copy_file(good, truncated);
  fs::resize_file(truncated, fs::file_size(good) / 2);
  expect_refused(truncated, "truncated");

  const std::string foreign = path("foreign.h5");
  {
    const h5::Handle f = h5::create_file(foreign);
    h5::write_dataset<real>(f.get(), "position", p.position.data(), p.size(), 3);
  }
  expect_refused(foreign, "no marker");

  const std::string precision = path("precision.h5");
  fs::copy_file(good, precision);
  {
    const h5::Handle f = open_for_edit(precision);
    ASSERT_GE(H5Adelete(f.get(), "real_bytes"), 0);
    h5::write_attribute<int>(f.get(), "real_bytes", sizeof(real) == 4 ? 8 : 4);
  }
  expect_refused(precision, "real size");

  const std::string lengths = path("lengths.h5");
  fs::copy_file(good, lengths);
  {
    const h5::Handle f = open_for_edit(lengths);
    ASSERT_GE(H5Ldelete(f.get(), "pressure", H5P_DEFAULT), 0);
    h5::write_dataset<real>(f.get(), "pressure", p.pressure.data(), p.size() - 1);
  }
  expect_refused(lengths, "lengths");
}

TEST_F(IoTest, FailedWriteLeavesNoTmp) {
  fs::create_directories(dir_);
  ParticleSet p = random_particles();
  p.pressure.pop_back();  // inconsistent set: must be refused before anything is renamed
  EXPECT_THROW(write_checkpoint(path("bad.h5"), p, CheckpointState{}), IoError);
  EXPECT_FALSE(fs::exists(path("bad.h5")));
  SnapshotWriter writer(dir_.string(), 3);
  EXPECT_THROW(writer.write(p, {}), IoError);
  EXPECT_FALSE(has_tmp_file(dir_));
  EXPECT_EQ(writer.count(), 0);
}

}  // namespace
}  // namespace mps

// The particle field list (MPS_PARTICLE_FIELDS) is the one place a field is declared:
// every consumer visits it. These tests enumerate the fields and check that each one
// reaches every consumer: re-ordering, removal, the packed halo record, HDF5
// checkpoints and snapshots, and the XDMF index.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "io/hdf5_handle.hpp"
#include "mps/io.hpp"
#include "mps/particles.hpp"

namespace mps::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> field_names() {
  std::vector<std::string> names;
  const ParticleSet p;
  for_each_field([&](const char* name, const auto&) { names.emplace_back(name); }, p);
  return names;
}

// A set whose every field holds distinct values: field f of particle i encodes (f, i).
ParticleSet distinct_particles(std::size_t n) {
  ParticleSet p;
  p.resize(n);
  int f = 0;
  for_each_field(
      [&](const char*, auto& a) {
        for (std::size_t i = 0; i < n; ++i) {
          std::vector<unsigned char> bytes(sizeof(a[i]));
          for (std::size_t b = 0; b < bytes.size(); ++b)
            bytes[b] = static_cast<unsigned char>(7 * f + 3 * i + b + 1);
          std::memcpy(&a[i], bytes.data(), bytes.size());
        }
        ++f;
      },
      p);
  return p;
}

// Bytes of particle i of every field, in list order.
std::vector<unsigned char> record(const ParticleSet& p, std::size_t i) {
  std::vector<unsigned char> r(kParticleRecordBytes);
  p.pack(i, r.data());
  return r;
}

TEST(ParticleFields, EveryFieldIsListedOnceWithItsBytes) {
  const std::vector<std::string> names = field_names();
  EXPECT_EQ(int(names.size()), kNumParticleFields);
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  for (const char* required : {"position", "velocity", "pressure", "number_density", "type", "id"})
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  std::size_t bytes = 0;
  const ParticleSet p;
  for_each_field([&](const char*, const auto& a) { bytes += sizeof(a[0]); }, p);
  EXPECT_EQ(bytes, kParticleRecordBytes);
}

TEST(ParticleFields, ReorderRemoveAppendAndPackCarryEveryField) {
  const ParticleSet p = distinct_particles(5);
  ParticleSet q = p;
  q.reorder(std::vector<int>{4, 3, 2, 1, 0});
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(record(q, i), record(p, 4 - i));
  q = p;
  q.remove_marked({0, 1, 0, 1, 0});
  ASSERT_EQ(q.size(), 3u);
  EXPECT_TRUE(q.consistent());
  EXPECT_EQ(record(q, 1), record(p, 2));
  ParticleSet r;
  r.append(p, 3);
  const std::vector<unsigned char> packed = record(p, 1);
  r.append_packed(packed.data());
  ASSERT_TRUE(r.consistent());
  EXPECT_EQ(record(r, 0), record(p, 3));
  EXPECT_EQ(record(r, 1), record(p, 1));
}

TEST(ParticleFields, CheckpointsSnapshotsAndXdmfHoldEveryField) {
  const fs::path dir = fs::temp_directory_path() / ("mps_fields_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const ParticleSet p = distinct_particles(4);
  write_checkpoint((dir.string() + ".h5"), p, CheckpointState{});
  ParticleSet back;
  CheckpointState st;
  read_checkpoint(dir.string() + ".h5", back, st);
  ASSERT_EQ(back.size(), p.size());
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(record(back, i), record(p, i));
  fs::remove(dir.string() + ".h5");

  SnapshotWriter writer(dir.string(), 3);
  const std::string snap = writer.write(p, {});
  {
    const h5::Handle f = h5::open_file(snap);
    for (const std::string& name : field_names())
      EXPECT_EQ(h5::dataset_shape(f.get(), name)[0], p.size()) << name;
  }
  std::ifstream xmf(dir / "particles.xmf");
  std::stringstream text;
  text << xmf.rdbuf();
  for (const std::string& name : field_names())
    EXPECT_NE(text.str().find(":/" + name + "<"), std::string::npos) << name;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace mps::test

// Full-precision checkpoints: every particle field as stored plus the run state.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "file_share.hpp"
#include "hdf5_handle.hpp"
#include "mps/io.hpp"

namespace mps {
namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(real), "Vec3 must be three packed reals");

constexpr int kFormatVersion = 1;
const char* const kLastSort = "last_sort_positions";  // optional: an N x 3 table

std::string where(const std::string& path) {
  return "checkpoint '" + path + "': ";
}

void write_string(hid_t file, const std::string& name, const std::string& text,
                  const FileShare& share) {
  h5::write_dataset<char>(file, name, text.data(), share.root_rows(text.size()), 0,
                          share.transfer());
}

std::string read_string(hid_t file, const std::string& name) {
  const auto shape = h5::dataset_shape(file, name);
  if (shape.size() != 1) throw IoError(name + " is not a 1-D text dataset");
  std::string text(static_cast<std::size_t>(shape[0]), '\0');
  h5::read_dataset<char>(file, name, text.data(), text.size());
  return text;
}

void write_state(hid_t f, const CheckpointState& s, const FileShare& share) {
  h5::write_attribute<int>(f, "mpsflow_checkpoint", kFormatVersion);
  h5::write_attribute<int>(f, "real_bytes", static_cast<int>(sizeof(real)));
  h5::write_attribute<std::int64_t>(f, "step", s.step);
  h5::write_attribute<double>(f, "time", s.time);
  h5::write_attribute<double>(f, "dt", s.dt);
  h5::write_attribute<double>(f, "next_output_time", s.next_output_time);
  h5::write_attribute<int>(f, "snapshot_index", s.snapshot_index);
  h5::write_attribute<double>(f, "n0_density", s.n0_density);
  h5::write_attribute<double>(f, "n0_gradient", s.n0_gradient);
  h5::write_attribute<double>(f, "n0_laplacian", s.n0_laplacian);
  h5::write_attribute<double>(f, "lambda0", s.lambda0);
  write_string(f, "case_text", s.case_text, share);
  write_string(f, "case_path", s.case_path, share);
  if (!s.last_sort_positions.empty())  // one process's file only (the runner's rule)
    h5::write_dataset<real>(f, kLastSort, s.last_sort_positions.data(),
                            s.last_sort_positions.size(), 3);
}

// The marker and real size come first: a foreign file or another build's checkpoint
// must be refused before any of its data is trusted.
void check_format(hid_t f) {
  if (H5Aexists(f, "mpsflow_checkpoint") <= 0) throw IoError("not an mpsflow checkpoint");
  const int version = h5::read_attribute<int>(f, "mpsflow_checkpoint");
  if (version != kFormatVersion) {
    throw IoError("unsupported checkpoint format " + std::to_string(version));
  }
  const int bytes = h5::read_attribute<int>(f, "real_bytes");
  if (bytes != static_cast<int>(sizeof(real))) {
    throw IoError("written with " + std::to_string(bytes) + "-byte reals, this build uses " +
                  std::to_string(sizeof(real)) + " (see MPS_DOUBLE)");
  }
}

CheckpointState read_state(hid_t f) {
  CheckpointState s;
  s.step = static_cast<long>(h5::read_attribute<std::int64_t>(f, "step"));
  s.time = h5::read_attribute<double>(f, "time");
  s.dt = h5::read_attribute<double>(f, "dt");
  s.next_output_time = h5::read_attribute<double>(f, "next_output_time");
  s.snapshot_index = h5::read_attribute<int>(f, "snapshot_index");
  s.n0_density = h5::read_attribute<double>(f, "n0_density");
  s.n0_gradient = h5::read_attribute<double>(f, "n0_gradient");
  s.n0_laplacian = h5::read_attribute<double>(f, "n0_laplacian");
  s.lambda0 = h5::read_attribute<double>(f, "lambda0");
  s.case_text = read_string(f, "case_text");
  s.case_path = read_string(f, "case_path");
  return s;
}

// The optional last sort's positions, one row per particle of the file.
std::vector<Vec3> read_last_sort(hid_t f, std::size_t particles) {
  if (H5Lexists(f, kLastSort, H5P_DEFAULT) <= 0) return {};
  const auto shape = h5::dataset_shape(f, kLastSort);
  if (shape.size() != 2 || shape[1] != 3 || shape[0] != particles)
    throw IoError(std::string(kLastSort) + " is not one row of 3 per particle");
  std::vector<Vec3> positions(particles);
  h5::read_dataset<real>(f, kLastSort, positions.data(), 3 * particles);
  return positions;
}

}  // namespace

void write_checkpoint(const std::string& path, const ParticleSet& particles,
                      const CheckpointState& state, const FileShare* shared) {
  const auto lock = h5::lock_library();
  h5::silence_errors();
  const FileShare& share = shared ? *shared : alone();
  const std::string tmp = path + ".tmp";
  const h5::Rows rows = share.rows(particles.size());
  try {
    h5::Handle file = share.create(tmp);
    write_state(file.get(), state, share);
    h5::write_particles(file.get(), particles, rows, share.transfer());
    file.close("the file");
    share.all_closed();
    if (share.root()) h5::commit_file(tmp, path);
  } catch (const IoError& e) {
    if (share.root()) h5::discard_file(tmp);
    throw IoError(where(path) + e.what());
  }
}

void read_checkpoint(const std::string& path, ParticleSet& particles, CheckpointState& state) {
  const auto lock = h5::lock_library();
  h5::silence_errors();
  try {
    const h5::Handle file = h5::open_file(path);
    check_format(file.get());
    // Read into temporaries so a failure leaves the caller's objects untouched.
    CheckpointState s = read_state(file.get());
    ParticleSet p = h5::read_particles(file.get());
    s.last_sort_positions = read_last_sort(file.get(), p.size());
    state = std::move(s);
    particles = std::move(p);
  } catch (const IoError& e) {
    throw IoError(where(path) + e.what());
  }
}

}  // namespace mps

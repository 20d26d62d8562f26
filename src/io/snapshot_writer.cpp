// SnapshotWriter: one HDF5 file per snapshot plus an XDMF temporal index for ParaView.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <type_traits>
#include <utility>

#include "file_share.hpp"
#include "hdf5_handle.hpp"
#include "mps/io.hpp"

namespace mps {
namespace {

namespace fs = std::filesystem;

std::string snapshot_name(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "snap_%06d.h5", index);
  return name;
}

void write_snapshot_file(const std::string& path, const ParticleSet& p, h5::Rows rows,
                         const SnapshotInfo& info, int dim, const FileShare& share) {
  h5::Handle file = share.create(path);
  const hid_t f = file.get();
  h5::write_particles(f, p, rows, share.transfer());
  h5::write_attribute<double>(f, "time", info.time);
  h5::write_attribute<std::int64_t>(f, "step", info.step);
  h5::write_attribute<double>(f, "dt", info.dt);
  h5::write_attribute<int>(f, "dim", dim);
  file.close("the file");
  share.all_closed();
}

std::string format_time(double t) {
  std::ostringstream s;
  s.precision(std::numeric_limits<double>::max_digits10);
  s << t;
  return s.str();
}

// One <DataItem> pointing into a snapshot file; dims is "N" or "N 3".
void data_item(std::ostream& out, const std::string& file, const std::string& set,
               const std::string& dims, const char* number_type, std::size_t precision) {
  out << "          <DataItem Dimensions=\"" << dims << "\" NumberType=\"" << number_type
      << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << file << ":/" << set
      << "</DataItem>\n";
}

void attribute(std::ostream& out, const std::string& file, const std::string& set, const char* kind,
               const std::string& dims, const char* number_type, std::size_t precision) {
  out << "        <Attribute Name=\"" << set << "\" AttributeType=\"" << kind
      << "\" Center=\"Node\">\n";
  data_item(out, file, set, dims, number_type, precision);
  out << "        </Attribute>\n";
}

// XDMF's name of a field's element type.
template <class T>
const char* xdmf_number_type() {
  using E = typename h5::FieldLayout<T>::Element;
  if constexpr (std::is_floating_point_v<E>) return "Float";
  if constexpr (sizeof(E) == 1) return "Char";
  return "Int";
}

// One uniform grid per snapshot: position is the geometry, every other field an attribute.
void grid(std::ostream& out, const std::string& file, double time, std::size_t n) {
  const std::string scalar = std::to_string(n);
  const std::string vector = scalar + " 3";
  out << "      <Grid Name=\"" << file << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << format_time(time) << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
      << "\" NodesPerElement=\"1\"/>\n";
  const ParticleSet layout;  // empty: only the field names and types are visited
  for_each_field(
      [&](const char* name, const auto& a) {
        using T = typename std::decay_t<decltype(a)>::value_type;
        using L = h5::FieldLayout<T>;
        const std::string dims = L::components == 1 ? scalar : vector;
        const std::size_t precision = sizeof(typename L::Element);
        if (std::string(name) == "position") {
          out << "        <Geometry GeometryType=\"XYZ\">\n";
          data_item(out, file, name, dims, xdmf_number_type<T>(), precision);
          out << "        </Geometry>\n";
        } else {
          attribute(out, file, name, L::components == 1 ? "Scalar" : "Vector", dims,
                    xdmf_number_type<T>(), precision);
        }
      },
      layout);
  out << "      </Grid>\n";
}

}  // namespace

SnapshotWriter::SnapshotWriter(std::string out_dir, int dim, int first_index,
                               const FileShare* share)
    : dir_(std::move(out_dir)), dim_(dim), index_(first_index), share_(share ? *share : alone()) {
  const auto lock = h5::lock_library();
  h5::silence_errors();
  if (!share_.root()) return;  // the root makes the folder and keeps the index
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw IoError("output folder '" + dir_ + "': " + ec.message());
  // A restarted run keeps the earlier snapshots in the index; missing ones were
  // deleted on purpose (e.g. to save space) and are simply left out.
  for (int i = 0; i < first_index; ++i) {
    const std::string file = snapshot_name(i);
    const std::string path = (fs::path(dir_) / file).string();
    if (!fs::exists(path)) continue;
    try {
      const h5::Handle h = h5::open_file(path);
      const double time = h5::read_attribute<double>(h.get(), "time");
      const auto shape = h5::dataset_shape(h.get(), "position");
      if (shape.size() != 2) throw IoError("position is not an N x 3 table");
      entries_.push_back({file, time, static_cast<std::size_t>(shape[0])});
    } catch (const IoError& e) {
      throw IoError("snapshot '" + path + "': " + e.what());
    }
  }
}

std::string SnapshotWriter::write(const ParticleSet& particles, const SnapshotInfo& info) {
  const std::string file = snapshot_name(index_);
  const std::string path = (fs::path(dir_) / file).string();
  const std::string tmp = path + ".tmp";
  const h5::Rows rows = share_.rows(particles.size());
  auto lock = h5::lock_library();
  try {
    write_snapshot_file(tmp, particles, rows, info, dim_, share_);
    if (share_.root()) h5::commit_file(tmp, path);
  } catch (const IoError& e) {
    if (share_.root()) h5::discard_file(tmp);
    throw IoError("snapshot '" + path + "': " + e.what());
  }
  lock.unlock();
  ++index_;
  if (!share_.root()) return path;
  entries_.push_back({file, info.time, static_cast<std::size_t>(rows.total)});
  write_xdmf();
  return path;
}

void SnapshotWriter::write_xdmf() const {
  const std::string path = (fs::path(dir_) / "particles.xmf").string();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << "<?xml version=\"1.0\" ?>\n"
        << "<Xdmf Version=\"3.0\">\n"
        << "  <Domain>\n"
        << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const Entry& e : entries_) grid(out, e.file, e.time, e.n);
    out << "    </Grid>\n"
        << "  </Domain>\n"
        << "</Xdmf>\n";
    out.close();
    if (!out) {
      h5::discard_file(tmp);
      throw IoError("xdmf '" + path + "': cannot write");
    }
  }
  try {
    h5::commit_file(tmp, path);
  } catch (const IoError& e) {
    h5::discard_file(tmp);
    throw IoError("xdmf '" + path + "': " + e.what());
  }
}

}  // namespace mps

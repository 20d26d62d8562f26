// Small RAII and checked-call helpers over the HDF5 C API, private to src/io.
// Every helper throws IoError with a bare reason; callers prefix the file name.
#pragma once

#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

#include "mps/io.hpp"

namespace mps::h5 {

// Owns one HDF5 identifier and releases it with the matching H5?close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(other.id_), closer_(other.closer_) { other.id_ = -1; }
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      release();
      id_ = other.id_;
      closer_ = other.closer_;
      other.id_ = -1;
    }
    return *this;
  }
  ~Handle() { release(); }

  hid_t get() const { return id_; }

  // Explicit close for the write path, where a failing close means lost data.
  void close(const std::string& what) {
    const herr_t status = release();
    if (status < 0) throw IoError("cannot close " + what);
  }

 private:
  herr_t release() {
    herr_t status = 0;
    if (id_ >= 0) status = closer_(id_);
    id_ = -1;
    return status;
  }
  hid_t id_ = -1;
  Closer closer_ = nullptr;
};

// HDF5 calls from several threads (a run's snapshot thread and its main thread) take
// turns under this lock: a parallel HDF5 library is not thread-safe (Debian's serial one
// is, and locks inside). Every entry point of src/io holds it while it calls HDF5.
inline std::unique_lock<std::mutex> lock_library() {
  static std::mutex library;
  return std::unique_lock<std::mutex>(library);
}

// HDF5 prints its own error stack by default; users should see only our messages.
inline void silence_errors() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

template <class T>
hid_t native_type();
template <>
inline hid_t native_type<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
inline hid_t native_type<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t native_type<int>() {
  return H5T_NATIVE_INT;
}
template <>
inline hid_t native_type<char>() {
  return H5T_NATIVE_CHAR;
}
template <>
inline hid_t native_type<std::int8_t>() {
  return H5T_NATIVE_INT8;
}
template <>
inline hid_t native_type<std::int16_t>() {
  return H5T_NATIVE_INT16;
}
template <>
inline hid_t native_type<std::int64_t>() {
  return H5T_NATIVE_INT64;
}

inline Handle checked(hid_t id, Handle::Closer closer, const std::string& what) {
  if (id < 0) throw IoError(what);
  return Handle(id, closer);
}

// access: the file access properties (MPI-IO where several processes share the file).
inline Handle create_file(const std::string& path, hid_t access = H5P_DEFAULT) {
  return checked(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access), H5Fclose,
                 "cannot create the file");
}

inline Handle open_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw IoError("no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0) throw IoError("not an HDF5 file");
  return checked(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
                 "cannot open the file (truncated or damaged)");
}

// The rows of a dataset one process writes: [offset, offset + count) of total. A file
// written by one process: all of them.
struct Rows {
  hsize_t offset = 0, count = 0, total = 0;
  static Rows all(std::size_t n) { return {0, n, n}; }
};

// Writes this process's rows of a total x cols array (cols == 0: a 1-D array) from
// contiguous memory. transfer: the transfer properties (collective where several
// processes share the file: then every one of them calls this, with or without rows).
template <class T>
void write_dataset(hid_t file, const std::string& name, const void* data, Rows rows,
                   std::size_t cols = 0, hid_t transfer = H5P_DEFAULT) {
  const int rank = cols == 0 ? 1 : 2;
  const hsize_t dims[2] = {rows.total, cols}, start[2] = {rows.offset, 0},
                count[2] = {rows.count, cols};
  const Handle space =
      checked(H5Screate_simple(rank, dims, nullptr), H5Sclose, "cannot create space for " + name);
  const Handle mine =
      checked(H5Screate_simple(rank, count, nullptr), H5Sclose, "cannot create space for " + name);
  // Every byte is written: no fill pass first (which a parallel file would do, collectively).
  const Handle creation =
      checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create properties for " + name);
  if (H5Pset_fill_time(creation.get(), H5D_FILL_TIME_NEVER) < 0)
    throw IoError("cannot set the fill time of " + name);
  const Handle set = checked(H5Dcreate2(file, name.c_str(), native_type<T>(), space.get(),
                                        H5P_DEFAULT, creation.get(), H5P_DEFAULT),
                             H5Dclose, "cannot create dataset " + name);
  const bool empty = rows.count * (cols == 0 ? 1 : cols) == 0;
  const bool selected =
      empty ? H5Sselect_none(space.get()) >= 0 && H5Sselect_none(mine.get()) >= 0
            : H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) >= 0;
  if (!selected) throw IoError("cannot select the rows of " + name);
  // An empty selection reads no byte, but HDF5 wants a buffer all the same.
  static const char nothing = 0;
  if (H5Dwrite(set.get(), native_type<T>(), mine.get(), space.get(), transfer,
               empty ? &nothing : data) < 0) {
    throw IoError("cannot write dataset " + name);
  }
}

// One process writing a whole rows x cols array.
template <class T>
void write_dataset(hid_t file, const std::string& name, const void* data, std::size_t rows,
                   std::size_t cols = 0) {
  write_dataset<T>(file, name, data, Rows::all(rows), cols);
}

// How a field's element is stored: a Vec3 as three reals (an N x 3 table), anything
// else as itself (a 1-D array).
template <class T>
struct FieldLayout {
  using Element = T;
  static constexpr std::size_t components = 1;
};
template <>
struct FieldLayout<Vec3> {
  using Element = real;
  static constexpr std::size_t components = 3;
};
static_assert(sizeof(Vec3) == 3 * sizeof(real), "Vec3 must be three packed reals");

// The particle datasets shared by snapshots and checkpoints: one per field, named after
// it. rows: where p's particles go (rows.count == p.size()).
inline void write_particles(hid_t file, const ParticleSet& p, Rows rows,
                            hid_t transfer = H5P_DEFAULT) {
  if (!p.consistent()) throw IoError("particle arrays have different lengths");
  if (rows.count != p.size()) throw IoError("particle rows do not match the particles");
  for_each_field(
      [&](const char* name, const auto& a) {
        using L = FieldLayout<typename std::decay_t<decltype(a)>::value_type>;
        write_dataset<typename L::Element>(file, name, a.data(), rows,
                                           L::components == 1 ? 0 : L::components, transfer);
      },
      p);
}

inline void write_particles(hid_t file, const ParticleSet& p) {
  write_particles(file, p, Rows::all(p.size()));
}

inline Handle open_dataset(hid_t file, const std::string& name) {
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) <= 0) throw IoError("no dataset " + name);
  return checked(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose,
                 "cannot open dataset " + name);
}

inline std::vector<hsize_t> dataset_shape(hid_t file, const std::string& name) {
  const Handle set = open_dataset(file, name);
  const Handle space = checked(H5Dget_space(set.get()), H5Sclose, "no space for " + name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw IoError("cannot read the shape of " + name);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) {
    throw IoError("cannot read the shape of " + name);
  }
  return dims;
}

// Reads a whole dataset into memory the caller sized from dataset_shape().
template <class T>
void read_dataset(hid_t file, const std::string& name, void* data, std::size_t count) {
  const Handle set = open_dataset(file, name);
  if (count == 0) return;
  if (H5Dread(set.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    throw IoError("cannot read dataset " + name);
  }
}

// Fields added after the first file layout: a file written before them lacks their
// dataset and reads as zeros, which is their value where unused.
inline bool added_later(const std::string& name) {
  return name == "compression";
}

// Every particle dataset, each checked to describe the same N particles as position.
inline ParticleSet read_particles(hid_t file) {
  const auto position = dataset_shape(file, "position");
  if (position.size() != 2 || position[1] != 3) throw IoError("position is not an N x 3 table");
  const hsize_t n = position[0];
  ParticleSet p;
  p.resize(static_cast<std::size_t>(n));
  for_each_field(
      [&](const char* name, auto& a) {
        if (added_later(name) && H5Lexists(file, name, H5P_DEFAULT) <= 0) return;  // zeros
        using L = FieldLayout<typename std::decay_t<decltype(a)>::value_type>;
        const std::vector<hsize_t> want =
            L::components == 1 ? std::vector<hsize_t>{n} : std::vector<hsize_t>{n, L::components};
        if (dataset_shape(file, name) != want)
          throw IoError(std::string(name) + " does not match position's " + std::to_string(n) +
                        (L::components == 1 ? " rows" : " x 3"));
        read_dataset<typename L::Element>(file, name, a.data(), a.size() * L::components);
      },
      p);
  return p;
}

template <class T>
void write_attribute(hid_t object, const std::string& name, T value) {
  const Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, "cannot create space for " + name);
  const Handle attr = checked(
      H5Acreate2(object, name.c_str(), native_type<T>(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose, "cannot create attribute " + name);
  if (H5Awrite(attr.get(), native_type<T>(), &value) < 0) {
    throw IoError("cannot write attribute " + name);
  }
}

template <class T>
T read_attribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) throw IoError("no attribute " + name);
  const Handle attr = checked(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose,
                              "cannot open attribute " + name);
  T value{};
  if (H5Aread(attr.get(), native_type<T>(), &value) < 0) {
    throw IoError("cannot read attribute " + name);
  }
  return value;
}

// Moves a finished temporary file onto its final name; the old file stays intact until then.
inline void commit_file(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw IoError("cannot rename " + tmp + ": " + ec.message());
}

// Removes a half-written temporary file when writing failed, keeping the folder clean.
inline void discard_file(const std::string& tmp) {
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
}

}  // namespace mps::h5

// How the processes of a run write one HDF5 file together. This base: one process
// alone writes every row. src/mpi/parallel_hdf5.hpp: the ranks of a communicator, each
// its own rows, through MPI-IO (a parallel HDF5 library).
#pragma once

#include <cstddef>
#include <string>

#include "hdf5_handle.hpp"

namespace mps {

class FileShare {
 public:
  virtual ~FileShare() = default;
  // Collective: the rows of this process's `local` particles among everyone's.
  virtual h5::Rows rows(std::size_t local) const { return h5::Rows::all(local); }
  // Collective: creates (truncates) the file.
  virtual h5::Handle create(const std::string& path) const { return h5::create_file(path); }
  // The transfer properties of every dataset write (collective where shared).
  virtual hid_t transfer() const { return H5P_DEFAULT; }
  // Collective, after each process closed the file: the root may rename it.
  virtual void all_closed() const {}
  // The process that renames finished files and keeps the XDMF index.
  virtual bool root() const { return true; }
  // The datasets that are not particles (a checkpoint's case text): the root's rows.
  h5::Rows root_rows(std::size_t n) const { return root() ? h5::Rows::all(n) : h5::Rows{0, 0, n}; }
};

// The one-process share: every writer's default.
inline const FileShare& alone() {
  static const FileShare one;
  return one;
}

}  // namespace mps

// The ranks of a communicator writing one HDF5 file together through MPI-IO (a
// parallel HDF5 library, MPS_HAVE_PARALLEL_HDF5): each rank writes its own particles,
// at the offset of the ranks before it, with collective transfers.
#pragma once

#ifdef MPS_HAVE_PARALLEL_HDF5
#include <mpi.h>

#include "io/file_share.hpp"

namespace mps {

class ParallelFileShare final : public FileShare {
 public:
  explicit ParallelFileShare(MPI_Comm comm);
  h5::Rows rows(std::size_t local) const override;
  h5::Handle create(const std::string& path) const override;
  hid_t transfer() const override { return transfer_.get(); }
  void all_closed() const override { MPI_Barrier(comm_); }
  bool root() const override { return rank_ == 0; }

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  h5::Handle access_, transfer_;
};

}  // namespace mps
#endif

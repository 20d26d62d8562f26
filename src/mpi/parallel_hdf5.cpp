#ifdef MPS_HAVE_PARALLEL_HDF5
#include "mpi/parallel_hdf5.hpp"

namespace mps {

ParallelFileShare::ParallelFileShare(MPI_Comm comm)
    : comm_(comm),
      access_(h5::checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file properties")),
      transfer_(
          h5::checked(H5Pcreate(H5P_DATASET_XFER), H5Pclose, "cannot create transfer properties")) {
  h5::silence_errors();
  MPI_Comm_rank(comm_, &rank_);
  if (H5Pset_fapl_mpio(access_.get(), comm_, MPI_INFO_NULL) < 0)
    throw IoError("cannot set MPI-IO file access");
  if (H5Pset_dxpl_mpio(transfer_.get(), H5FD_MPIO_COLLECTIVE) < 0)
    throw IoError("cannot set collective transfers");
}

h5::Rows ParallelFileShare::rows(std::size_t local) const {
  unsigned long long mine = local, before = 0, total = 0;
  MPI_Exscan(&mine, &before, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
  if (rank_ == 0) before = 0;  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
  return {before, mine, total};
}

h5::Handle ParallelFileShare::create(const std::string& path) const {
  return h5::create_file(path, access_.get());
}

}  // namespace mps
#endif

#include "mpi/gather.hpp"

#include <algorithm>
#include <numeric>
#include <vector>

namespace mps {
namespace {

// One field of every rank, in rank order, on root (counts in elements, per rank).
template <class T>
std::vector<T> gather_field(MPI_Comm comm, const std::vector<T>& local,
                            const std::vector<int>& counts, int root) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::vector<int> sizes(counts.size()), offsets(counts.size(), 0);
  for (std::size_t r = 0; r < counts.size(); ++r) sizes[r] = counts[r] * int(sizeof(T));
  std::partial_sum(sizes.begin(), sizes.end() - 1, offsets.begin() + 1);
  std::vector<T> all(rank == root ? std::accumulate(counts.begin(), counts.end(), std::size_t(0))
                                  : 0);
  MPI_Gatherv(local.data(), int(local.size() * sizeof(T)), MPI_BYTE, all.data(), sizes.data(),
              offsets.data(), MPI_BYTE, root, comm);
  return all;
}

}  // namespace

ParticleSet gather_particles(MPI_Comm comm, const ParticleSet& local, int root) {
  int ranks = 1, rank = 0;
  MPI_Comm_size(comm, &ranks);
  MPI_Comm_rank(comm, &rank);
  std::vector<int> counts(ranks, 0);
  const int n = static_cast<int>(local.size());
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  ParticleSet all;
  for_each_field(
      [&](const char*, auto& to, const auto& from) { to = gather_field(comm, from, counts, root); },
      all, local);
  if (rank != root) return all;
  all.sort_by_id();  // files and comparisons that do not depend on the rank count
  return all;
}

}  // namespace mps

// The halo path a run takes where ranks share GPUs (halo_path_for): the split stages,
// unless a GPU is time-shared (several ranks' processes, no CUDA MPS daemon), where a
// rank's queued rest of a stage holds the GPU while the others' packs wait behind it.
#include <gtest/gtest.h>

#include "mpi/halo_exchange.hpp"
#include "mpi_support.hpp"
#include "mps/cuda_backend.hpp"

namespace mps::test {
namespace {

TEST(GpuSharing, SplitStagesUnlessAGpuIsTimeShared) {
  const GpuSharing alone{1, false, false}, shared{2, false, true}, daemon{2, true, false};
  EXPECT_EQ(halo_path_for(HaloPath::kSlots, false, true, alone), HaloPath::kSlots);
  EXPECT_EQ(halo_path_for(HaloPath::kSlots, false, true, shared), HaloPath::kSlotsAfterStages);
  EXPECT_EQ(halo_path_for(HaloPath::kSlots, false, true, daemon), HaloPath::kSlots);
  // The case's choice stands; the CPU's state is not on a GPU; the other paths stay.
  EXPECT_EQ(halo_path_for(HaloPath::kSlots, true, true, shared), HaloPath::kSlots);
  EXPECT_EQ(halo_path_for(HaloPath::kSlots, false, false, shared), HaloPath::kSlots);
  EXPECT_EQ(halo_path_for(HaloPath::kState, false, true, shared), HaloPath::kState);
}

// Every rank of this run shares one node; on a node with one GPU they all share it
// (counted by its UUID), with none no rank has a GPU to share.
TEST(GpuSharing, RanksOnTheGpuCountedByItsUuid) {
  const GpuSharing s = gpu_sharing(MPI_COMM_WORLD);
  const int gpus = cuda_device_count();
  if (gpus == 0) {
    EXPECT_EQ(s.ranks_on_gpu, 0);
    EXPECT_FALSE(s.time_shared);
  } else if (gpus == 1) {
    EXPECT_EQ(s.ranks_on_gpu, world_size());
    EXPECT_EQ(s.time_shared, world_size() > 1 && !s.mps_daemon);
  } else {
    GTEST_SKIP() << gpus << " GPUs: which ranks share one depends on the round robin";
  }
}

}  // namespace
}  // namespace mps::test

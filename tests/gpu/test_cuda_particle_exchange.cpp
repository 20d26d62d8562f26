// The decomposed run's rebuild on the device (cuda/particle_exchange.cu) against the
// CPU's on the host arrays (solver/particle_exchange.cpp), Ginkgo style: the same boxes,
// the same particles in the same order, so the records bound for each peer and the
// particles left must agree byte for byte. No MPI: the boxes are cut by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/cuda_backend.hpp"
#include "mps/solver.hpp"
#include "neighbour/bucket_grid.hpp"
#include "solver/step_backend.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

using testing::field_difference;

class CudaParticleExchange : public testing::GpuTest {};

// The grid cut along x into three boxes: this rank the middle one, the peers on each
// side, so that the dam break's water column crosses both cuts.
TEST_F(CudaParticleExchange, RecordsAndRemainingParticlesMatchTheCpu) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  auto cpu = make_solver(Backend::kCpu, c, SolverOptions{});
  auto gpu = make_solver(Backend::kCuda, c, SolverOptions{});
  const GridGeometry g = cpu->grid().geometry();
  const int cut1 = g.nx / 6, cut2 = g.nx / 3;  // the column fills the first 40 % or so
  auto box = [&](int lo, int hi) {
    CellBox b;
    b.lo[0] = lo, b.hi[0] = hi, b.hi[1] = g.ny, b.hi[2] = g.nz;
    return b;
  };
  const std::vector<CellBox> peers = {box(0, cut1), box(cut2, g.nx)};
  const ExchangeBoxes boxes{g, box(cut1, cut2), peers.data(), int(peers.size())};

  const auto both = [&](auto&& op) {
    const auto a = op(cpu->backend());
    const auto b = op(gpu->backend());
    EXPECT_EQ(field_difference(cpu->host_particles(), gpu->host_particles()), "");
    return std::make_pair(a, b);
  };
  // Halo copies: the records per peer, and nothing removed.
  const auto halo =
      both([&](StepBackend& b) { return b.take_for_peers(ExchangeKind::kHalo, boxes); });
  ASSERT_EQ(halo.first.size(), peers.size());
  for (std::size_t k = 0; k < peers.size(); ++k) {
    SCOPED_TRACE("halo records for peer " + std::to_string(k));
    EXPECT_FALSE(halo.first[k].empty()) << "the cut passes no particle";
    EXPECT_EQ(halo.first[k], halo.second[k]);
  }
  // Migration: the records per peer and the particles left, in their order.
  const auto gone =
      both([&](StepBackend& b) { return b.take_for_peers(ExchangeKind::kMigrate, boxes); });
  for (std::size_t k = 0; k < peers.size(); ++k) {
    SCOPED_TRACE("migrants for peer " + std::to_string(k));
    EXPECT_FALSE(gone.first[k].empty());
    EXPECT_EQ(gone.first[k], gone.second[k]);
  }
  // The migrants back as halo copies (fluid typed wall), then removed again by id.
  std::vector<unsigned char> back = gone.first[0];
  back.insert(back.end(), gone.first[1].begin(), gone.first[1].end());
  both([&](StepBackend& b) {
    b.add_records(ExchangeKind::kHalo, back);
    return 0;
  });
  std::vector<std::int64_t> ids;
  for (std::size_t m = 0; m < back.size() / kParticleRecordBytes; ++m)
    ids.push_back(record_id(back.data() + m * kParticleRecordBytes));
  std::sort(ids.begin(), ids.end());
  both([&](StepBackend& b) {
    b.remove_ids(ids);
    return 0;
  });
  // And the solvers still step alike from there (the next sort rebuilds everything).
  for (int k = 0; k < 5; ++k) cpu->step(), gpu->step();
  ParticleSet a = cpu->host_particles(), b = gpu->host_particles();
  a.sort_by_id();
  b.sort_by_id();
  ASSERT_EQ(a.size(), b.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, double(norm2(a.position[i] - b.position[i])));
  EXPECT_LT(std::sqrt(worst), 1e-4 * c.physics.l0);
}

}  // namespace
}  // namespace mps

// A decomposed run's split stages on one GPU, no MPI (StagePart, Solver::run_stages):
// each stage the peers read computed for the sent slots first and for the rest after
// must give the whole stage's results to the last bit, and the halo's pack between the
// two parts (which applies the update the rest will, cuda/halo_values.cu) must hold the
// values those slots have once the stage is whole.
#include <gtest/gtest.h>

#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "mps/case.hpp"
#include "mps/solver.hpp"
#include "physics/pair_terms.hpp"
#include "physics/particle_view.hpp"
#include "solver/step_backend.hpp"
#include "support/particle_compare.hpp"

namespace mps {
namespace {

// Hooks that split every stage: a third of the particles (by id) are sent (their motion
// after a stage: the fluid ones), nothing is received, and every pack is checked against
// the particles after the whole stage.
class SplitStagesChecked final : public StepHooks {
 public:
  void at(Point point, Solver& s) override {
    if (point != kAfterSort || sorts_ == s.rebuild_count()) return;
    sorts_ = s.rebuild_count();
    s.pull_host();
    const ParticleSet& p = s.local_particles();
    slots_ = {};
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.id[i] % 3 != 0) continue;
      slots_.sent.push_back(int(i));
      if (is_fluid(p.type[i])) slots_.sent_fluid.push_back(int(i));
    }
    s.backend().set_halo_slots(slots_);
  }
  bool overlaps() const override { return true; }
  void send(Point point, Solver& s) override {
    s.backend().pack_halo_values(fields(point), HaloMemory::kHost);
  }
  void receive(Point point, Solver& s) override {
    const HaloFields f = fields(point);
    const HaloBuffers b = s.backend().packed_halo_values();
    const std::vector<int>& sent = slots_.sent_for(f);
    const std::vector<real> packed(b.sent, b.sent + sent.size() * halo_width(f));
    s.backend().unpack_halo_values(f, HaloMemory::kHost);
    s.pull_host();  // waits for the rest of the stage
    std::vector<real> whole;
    pack_halo_slots(f, host_view(s.local_particles()), sent, whole);
    mismatches += std::memcmp(packed.data(), whole.data(), packed.size() * sizeof(real)) != 0;
    ++packs;
  }

  long packs = 0, mismatches = 0;

 private:
  static HaloFields fields(Point point) {
    return point == kAfterDensity || point == kAfterWallPressure ? HaloFields::kPressure
                                                                 : HaloFields::kFluidMotion;
  }
  HaloSlots slots_;
  long sorts_ = -1;
};

class CudaSplitStages : public testing::GpuTest {};

TEST_F(CudaSplitStages, SentSlotsFirstMatchTheWholeStagesBitForBit) {
  constexpr long kSteps = 300;
  struct Variant {
    const char* scheme;
    const char* wall_pressure;
  };
  for (const Variant v : {Variant{"pflow", "density"}, Variant{"textbook", "density"},
                          Variant{"pflow", "extrapolated"}})
    for (const char* engine : {"", "thread"})
      for (const bool graphs : {true, false}) {
        SCOPED_TRACE(std::string(v.scheme) + ", walls " + v.wall_pressure + ", engine '" + engine +
                     "'" + (graphs ? "" : ", no graphs"));
        const Case c =
            load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                      {std::string("case.scheme=\"") + v.scheme + "\"",
                       std::string("physics.wall_pressure=\"") + v.wall_pressure + "\""});
        SolverOptions o;
        o.engine = engine;
        o.steps_on_gpu = false;  // as with hooks
        auto whole = testing::gpu_solver(c, o);
        o.cuda_graphs = graphs;  // the split stages' segments replayed as graphs, or not
        auto split = testing::gpu_solver(c, o);
        SplitStagesChecked hooks;
        split->set_hooks(&hooks);
        ASSERT_TRUE(split->backend().splits_stages());
        for (long k = 0; k < kSteps; ++k) {
          whole->step();
          split->step();
        }
        testing::expect_same_run(*whole, *split);
        // Every stage the peers read went in two parts: the viscosity, the collision, the
        // density and the gradient, and the walls' pressures where extrapolated.
        const long stages = 4 + (std::string(v.wall_pressure) == "extrapolated");
        EXPECT_EQ(split->backend().split_parts(), kSteps * stages);
        EXPECT_EQ(hooks.packs, kSteps * stages);
        EXPECT_EQ(hooks.mismatches, 0);
        // The segments are captured again only where the side or the slots changed.
        const long replayed = split->backend().replayed_segments();
        if (graphs)
          EXPECT_GT(replayed, kSteps * stages / 2);
        else
          EXPECT_EQ(replayed, 0);
        std::cout << "  " << v.scheme << ", walls " << v.wall_pressure << ", engine '" << engine
                  << "'" << (graphs ? "" : ", no graphs") << ": " << kSteps << " steps, "
                  << split->rebuild_count() << " rebuilds, " << hooks.packs << " packs checked, "
                  << replayed << " segments replayed\n";
      }
}

}  // namespace
}  // namespace mps

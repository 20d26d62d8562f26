// A tank at rest: the pressure settles to rho g (H - z) and no particle is lost.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "mps/solver.hpp"

namespace mps {
namespace {

struct Layer {
  double pressure = 0, z = 0;
  long samples = 0;
};

// Adds the current fluid pressures to horizontal layers one l0 thick (by height z).
void sample_layers(Solver& s, std::map<long, Layer>& layers) {
  s.update_output_fields();
  const ParticleSet& p = s.host_particles();
  const double l0 = s.params().l0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    Layer& layer = layers[std::lround(p.position[i].z / l0)];
    layer.pressure += p.pressure[i];
    layer.z += p.position[i].z;
    ++layer.samples;
  }
}

double top_of_fluid(const ParticleSet& p) {
  double top = -1e30;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) top = std::max(top, double(p.position[i].z));
  return top;
}

// A 6 x 6 x 15 water block (H = 0.15 m) keeps the run near 30 s; sound crosses it in
// 0.01 s, so 0.2 s settles it and the next 0.2 s are averaged (30 samples).
TEST(Hydrostatic, PressureSettlesToRhoGDepth) {
  const double end = 0.4, average_from = 0.2;
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/hydrostatic.toml",
                           {"tank.interior=[0.06,0.06,0.2]", "fluid.size=[0.06,0.06,0.145]"});
  const std::size_t fluid = c.particles.count(kFluid);
  const double rho = c.physics.rho, g = -c.physics.gravity[2];
  const double H = top_of_fluid(c.particles) + 0.5 * c.physics.l0;
  Solver s(c, SolverOptions{});
  std::map<long, Layer> layers;
  const auto t0 = std::chrono::steady_clock::now();
  while (s.time() < end) {
    s.step();
    // a broken run blows up or shrinks dt to nothing: fail instead of hanging
    ASSERT_TRUE(std::isfinite(s.last_max_speed())) << "t = " << s.time();
    ASSERT_LT(s.step_count(), 6000) << "dt collapsed at t = " << s.time();
    if (s.time() >= average_from && s.step_count() % 50 == 0) sample_layers(s, layers);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  double worst = 0, mean = 0;
  for (const auto& [index, layer] : layers) {
    const double samples = double(layer.samples);
    const double z = layer.z / samples, p = layer.pressure / samples;
    const double err = std::abs(p - rho * g * (H - z)) / (rho * g * H);
    std::cout << "  z=" << z << " P=" << p << " expected " << rho * g * (H - z) << " error " << err
              << "\n";
    worst = std::max(worst, err);
    mean += err / double(layers.size());
  }
  std::cout << "hydrostatic: " << s.step_count() << " steps in " << seconds
            << " s; layer error / (rho g H): mean " << mean << ", worst " << worst << "\n";
  // Measured (this case, release build): mean 0.039, worst layer 0.067, the pressure
  // a few per cent below rho g (H - z) throughout, as weakly compressible MPS gives
  // (physics.md). The bounds sit just above; 0.1 would signal a physics fault.
  EXPECT_LT(mean, 0.05);
  EXPECT_LT(worst, 0.08);

  const ParticleSet& p = s.host_particles();
  EXPECT_EQ(p.count(kInactive), 0u);
  EXPECT_EQ(p.count(kFluid), fluid);
  EXPECT_EQ(p.size(), c.particles.size());
}

}  // namespace
}  // namespace mps

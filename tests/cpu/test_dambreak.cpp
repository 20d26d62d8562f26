// Dam breaks: the surge front against Martin & Moyce (1952), and the textbook's 3D
// case run to its end without losing fluid.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "app/surge_front.hpp"
#include "mps/solver.hpp"
#include "support/perturb.hpp"

namespace mps {
namespace {

struct SurgePoint {
  double T, Z;  // T = t sqrt(2 g / a), Z = (front - wall) / a
};

std::vector<SurgePoint> read_surge_data(const std::string& path) {
  std::vector<SurgePoint> points;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;  // comments, header
    std::istringstream row(line);
    SurgePoint p;
    char comma;
    if (row >> p.T >> comma >> p.Z) points.push_back(p);
  }
  return points;
}

// Inner face of the wall ahead of the column: the first wall layer beyond the fluid
// at the fluid's height (the floor and side walls lie below or beside it).
double far_wall_face(const Case& c) {
  const ParticleSet& p = c.particles;
  double fluid_x = -1e30, z_low = 1e30;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) {
      fluid_x = std::max(fluid_x, double(p.position[i].x));
      z_low = std::min(z_low, double(p.position[i].z));
    }
  double wall = 1e30;
  const double y_mid = 0.5 * (c.physics.domain_min[1] + c.physics.domain_max[1]);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kWall && p.position[i].x > fluid_x && p.position[i].z >= z_low &&
        std::abs(p.position[i].y - y_mid) < c.physics.l0)
      wall = std::min(wall, double(p.position[i].x));
  return wall - 0.5 * c.physics.l0;
}

bool inside_domain(Vec3 r, const PhysicsParams& p) {
  return r.x >= p.domain_min[0] && r.x <= p.domain_max[0] && r.y >= p.domain_min[1] &&
         r.y <= p.domain_max[1] && r.z >= p.domain_min[2] && r.z <= p.domain_max[2];
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(DamBreak, SurgeFrontFollowsMartinMoyce) {
  // The experiment's points ship with the project: a missing or empty file is a failure.
  const std::string data = MPS_SOURCE_DIR "/validation/data/martin_moyce_1952_surge_front.csv";
  ASSERT_TRUE(std::ifstream(data).good()) << "cannot read the surge-front data " << data;
  std::vector<SurgePoint> experiment = read_surge_data(data);
  ASSERT_FALSE(experiment.empty()) << "no surge-front points in " << data;
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_small.toml");
  const double a = c.column_width, x0 = c.wall_face_x, g = -c.physics.gravity[2];
  ASSERT_GT(a, 0);
  // As far as the tank allows: up to a column width short of the far wall.
  const double z_max = (far_wall_face(c) - x0) / a - 1;
  std::vector<SurgePoint> usable;
  for (const SurgePoint& p : experiment)
    if (p.Z < z_max) usable.push_back(p);
  ASSERT_GE(usable.size(), 10u) << "Z up to " << z_max;

  Solver s(c, SolverOptions{});
  const double time_scale = std::sqrt(2 * g / a);
  double sum = 0, worst = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const SurgePoint& p : usable) {
    while (s.time() * time_scale < p.T) {
      s.step();
      // a broken run blows up or shrinks dt to nothing: fail instead of hanging
      ASSERT_TRUE(std::isfinite(s.last_max_speed())) << "t = " << s.time();
      ASSERT_LT(s.step_count(), 5000) << "dt collapsed at t = " << s.time();
    }
    const double Z = (surge_front(s.host_particles(), c.physics.l0) - x0) / a;
    const double err = std::abs(Z - p.Z) / p.Z;
    std::cout << "  T=" << s.time() * time_scale << " Z=" << Z << " experiment " << p.Z << " error "
              << err << "\n";
    sum += err;
    worst = std::max(worst, err);
  }
  const double mean = sum / double(usable.size());
  std::cout << "surge front: " << usable.size() << " points, " << s.step_count() << " steps in "
            << seconds_since(t0) << " s; relative error mean " << mean << ", max " << worst << "\n";
  EXPECT_LT(mean, 0.10);
}

// The 2D column of cases/dambreak_2d.toml (a = 0.1 m) at spacing l0: the leading edge of
// the water (app/surge_front.hpp; Z = 1 at t = 0) at the experiment's times. seed > 0:
// the fluid moved off its lattice by up to 1e-4 l0 (an ensemble member).
std::vector<double> front_at(double l0, const std::vector<SurgePoint>& points, unsigned seed = 0) {
  const double a = 0.1;
  const std::string size =
      "fluid.size=[" + std::to_string(a - l0 / 2) + "," + std::to_string(2 * a - l0 / 2) + "]";
  Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak_2d.toml",
                     {"particles.spacing=" + std::to_string(l0), size});
  if (seed > 0) perturb(c, 1e-4, seed);
  EXPECT_NEAR(c.column_width, a, 1e-9);
  const double time_scale = std::sqrt(2 * -c.physics.gravity[1] / a);
  Solver s(c, SolverOptions{});
  std::vector<double> Z;
  for (const SurgePoint& p : points) {
    while (s.time() * time_scale < p.T) {
      s.step();
      if (!std::isfinite(s.last_max_speed()) || s.step_count() > 20000) {
        ADD_FAILURE() << "l0 = " << l0 << ": the run broke at t = " << s.time();
        return {};
      }
    }
    Z.push_back((surge_front(s.host_particles(), l0) - c.wall_face_x) / a);
  }
  return Z;
}

double rms_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0;
  for (std::size_t k = 0; k < a.size(); ++k) sum += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(sum / double(a.size()));
}

double mean_error(const std::vector<double>& Z, const std::vector<SurgePoint>& points) {
  double sum = 0;
  for (std::size_t k = 0; k < Z.size(); ++k) sum += std::abs(Z[k] - points[k].Z) / points[k].Z;
  return sum / double(Z.size());
}

// The ensemble mean of front_at over `members` starts (the lattice and members - 1
// perturbed ones).
std::vector<double> mean_front_at(double l0, const std::vector<SurgePoint>& points,
                                  unsigned members) {
  std::vector<double> mean(points.size(), 0);
  for (unsigned seed = 0; seed < members; ++seed) {
    const std::vector<double> z = front_at(l0, points, seed);
    if (z.size() != points.size()) return {};
    for (std::size_t k = 0; k < z.size(); ++k) mean[k] += z[k] / members;
  }
  return mean;
}

// The solver converges with itself: halving l0 at least halves the change of the front
// (first order). Against the experiment the error does not fall (the run leads the
// experiment by a time offset that converges, about dT = 0.2): printed, and stated as
// the gap in docs/validation.md, not asserted.
// One run per spacing does not measure the order: the order of the float sums alone gave
// observed orders from 0.5 to 1.4 (profiling/RESULTS.md, ninth and tenth sessions), the
// front's splashing sheet amplifying rounding. So each spacing's front is the mean over
// an ensemble of starts that differ by 1e-4 l0.
TEST(DamBreak, SurgeFront2DConvergesWithSpacing) {
  constexpr unsigned kMembers = 4;
  const std::string data = MPS_SOURCE_DIR "/validation/data/martin_moyce_1952_surge_front.csv";
  const std::vector<SurgePoint> points = read_surge_data(data);
  ASSERT_GE(points.size(), 10u) << data;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<double> z10 = mean_front_at(0.01, points, kMembers),
                            z5 = mean_front_at(0.005, points, kMembers),
                            z2 = mean_front_at(0.0025, points, kMembers);
  ASSERT_EQ(z2.size(), points.size());
  const double coarse = rms_difference(z10, z5), fine = rms_difference(z5, z2);
  std::cout << "2D surge front, ensemble means of " << kMembers << ": |Z10 - Z5| " << coarse
            << ", |Z5 - Z2.5| " << fine << " (observed order " << std::log2(coarse / fine)
            << "); error against Martin & Moyce " << mean_error(z10, points) << ", "
            << mean_error(z5, points) << ", " << mean_error(z2, points) << " at 10, 5, 2.5 mm; "
            << seconds_since(t0) << " s\n";
  EXPECT_LT(fine, 0.5 * coarse);
}

// The column's centre-of-mass acceleration just after the release, from potential flow
// (Stansby, Chegini & Barnes 1998, J. Fluid Mech. 374: 407; Korobkin & Yilmaz 2009,
// J. Eng. Math. 63: 293): at t = 0+ the pressure solves Laplace's equation in the column
// (width a against the back wall, height h) with p = 0 on the top and the face,
// dp/dx = 0 at the back wall and dp/dy = -rho g on the floor (no vertical acceleration
// there). With k_n = (n + 1/2) pi / h,
//   p / rho = g (h - y) - (2 g / h) sum_n cos(k_n y) cosh(k_n (x + a)) / (k_n^2 cosh(k_n a)),
// so the mean horizontal acceleration is the back wall's force over the mass,
//   A_x = [g h^2 / 2 - (2 g / h) sum_n (-1)^n / (k_n^3 cosh(k_n a))] / (a h),
// and the vertical one -g plus the floor's force over the mass,
//   A_y = -g + [g h a - (2 g / h) sum_n tanh(k_n a) / k_n^3] / (a h).
// Independent of the experiment's release and of the solver's resolution.
struct ColumnAcceleration {
  double x, y;
};

ColumnAcceleration potential_flow_acceleration(double a, double h, double g) {
  double wall = 0, floor = 0;
  for (int n = 0; n < 20000; ++n) {
    const double k = (n + 0.5) * M_PI / h, e = std::exp(-2 * k * a);
    const double sech = 2 * std::sqrt(e) / (1 + e), tanh = (1 - e) / (1 + e);
    wall += (n % 2 ? -1.0 : 1.0) * sech / (k * k * k);
    floor += tanh / (k * k * k);
  }
  return {(g * h * h / 2 - 2 * g / h * wall) / (a * h),
          -g + (g * h * a - 2 * g / h * floor) / (a * h)};
}

// 2 (r_cm(t) - r_cm(0)) / t^2 averaged over t = 25, 30 and 35 ms: late enough that the
// weakly compressible start from zero pressure (a few h/c = 13 ms) has built the
// pressure, early enough that the t^2 law's next term is small; within 5 %, the issue's
// accuracy target, of potential flow at every spacing (the measured values are within
// 2-3 %: docs/validation.md).
ColumnAcceleration measured_acceleration(const std::string& case_file,
                                         const std::vector<std::string>& sets) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + case_file, sets);
  const bool planar = c.physics.dim == 2;  // (x, y) plane, y up; else z up
  Solver s(c, SolverOptions{});
  auto centre = [&](const ParticleSet& p) {
    double x = 0, y = 0;
    int n = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.type[i] == kFluid) {
        x += p.position[i].x;
        y += planar ? p.position[i].y : p.position[i].z;
        ++n;
      }
    return ColumnAcceleration{x / n, y / n};
  };
  const ColumnAcceleration start = centre(s.host_particles());
  ColumnAcceleration sum{0, 0};
  const double times[] = {0.025, 0.030, 0.035};
  for (double t : times) {
    while (s.time() < t) s.step();
    const ColumnAcceleration now = centre(s.host_particles());
    const double t2 = s.time() * s.time();
    sum.x += 2 * (now.x - start.x) / t2 / 3;
    sum.y += 2 * (now.y - start.y) / t2 / 3;
  }
  return sum;
}

void expect_potential_flow(const std::string& case_file, const std::vector<std::string>& sets,
                           double a, double h) {
  const ColumnAcceleration theory = potential_flow_acceleration(a, h, 9.81);
  const ColumnAcceleration sim = measured_acceleration(case_file, sets);
  std::cout << case_file << " " << sets[0] << ": A_x " << sim.x / 9.81 << " g (potential flow "
            << theory.x / 9.81 << " g), A_y " << sim.y / 9.81 << " g (" << theory.y / 9.81
            << " g)\n";
  EXPECT_NEAR(sim.x / theory.x, 1.0, 0.05);
  EXPECT_NEAR(sim.y / theory.y, 1.0, 0.05);
}

TEST(DamBreak, EarlyCollapseFollowsPotentialFlow) {
  // the n^2 = 2 column (a = 0.1 m, h = 0.2 m): A_x = 0.228 g, A_y = -0.730 g
  const ColumnAcceleration theory = potential_flow_acceleration(0.1, 0.2, 9.81);
  EXPECT_NEAR(theory.x / 9.81, 0.228, 0.001);
  EXPECT_NEAR(theory.y / 9.81, -0.730, 0.001);
  for (double l0 : {0.01, 0.005})
    expect_potential_flow(
        "/cases/dambreak_2d.toml",
        {"particles.spacing=" + std::to_string(l0),
         "fluid.size=[" + std::to_string(0.1 - l0 / 2) + "," + std::to_string(0.2 - l0 / 2) + "]"},
        0.1, 0.2);
  expect_potential_flow("/cases/dambreak_small.toml",
                        {"particles.spacing=0.01", "fluid.size=[0.095,0.1,0.195]"}, 0.1, 0.2);
}

// The 2D dam break of Marrone et al. (2011) as shipped (H/60) against a converged SPH
// solution of the same instantaneous release (TrixiParticles.jl at H/400,
// validation/data/dambreak2d_front_trixiparticles_h400.csv): the leading particle, as the
// reference measures it, within 5 % (the front target) on average over
// t* = 0.25-2.2. docs/validation.md has H/60-H/240. (At H/30 the case's minimum-form
// gradient lags by 8 %: too coarse for this front; about 100 s on 2 cores at H/60.)
TEST(DamBreak, SurgeFront2DFollowsConvergedSph) {
  const std::string data =
      MPS_SOURCE_DIR "/validation/data/dambreak2d_front_trixiparticles_h400.csv";
  std::ifstream in(data);
  ASSERT_TRUE(in.good()) << data;
  std::vector<std::pair<double, double>> reference;  // t*, x/H (delta-SPH)
  for (std::string line; std::getline(in, line);) {
    double t = 0, x = 0;
    char comma = 0;
    std::istringstream row(line);
    if (line.empty() || line[0] == '#' || !(row >> t >> comma >> x)) continue;
    if (t >= 0.25 && t <= 2.2) reference.emplace_back(t, x);
  }
  ASSERT_GE(reference.size(), 30u) << data;
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/dambreak2d_pressure.toml", {});
  const double H = 0.6, time_scale = std::sqrt(-c.physics.gravity[1] / H);
  Solver s(c, SolverOptions{});
  double sum = 0;
  for (const auto& [t_star, x_ref] : reference) {
    while (s.time() * time_scale < t_star) {
      s.step();
      ASSERT_TRUE(std::isfinite(s.last_max_speed())) << "t = " << s.time();
    }
    sum += std::abs(leading_particle(s.host_particles(), c.physics.l0) / H - x_ref) / x_ref;
  }
  const double mean = sum / double(reference.size());
  std::cout << "2D front against converged SPH at H/60: mean relative error " << mean << "\n";
  EXPECT_LT(mean, 0.05);
}

TEST(DamBreak, TextbookCaseRunsToItsEnd) {
  const Case c = load_case(std::string(MPS_SOURCE_DIR) + "/cases/textbook_dambreak.toml");
  ASSERT_EQ(c.particles.size(), 19136u);
  const std::size_t fluid = c.particles.count(kFluid);
  Solver s(c, SolverOptions{});
  const auto t0 = std::chrono::steady_clock::now();
  while (s.time() < c.run.end_time - 0.5 * c.physics.dt_fixed) s.step();
  std::cout << "textbook dam break: " << s.step_count() << " steps to t=" << s.time() << " in "
            << seconds_since(t0) << " s\n";
  const ParticleSet& p = s.host_particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    ASSERT_TRUE(std::isfinite(p.position[i].x) && std::isfinite(p.position[i].y) &&
                std::isfinite(p.position[i].z))
        << "particle id " << p.id[i];
  EXPECT_TRUE(std::isfinite(s.last_max_speed()));
  // From 0.72 s on, the run-up on the far wall splashes over the open-topped walls and
  // a few drops leave the domain (11 of 3,380 in this run), as in the textbook, whose
  // ghosts they are. Fluid may only be lost that way: outside the domain, and rarely.
  EXPECT_EQ(p.count(kFluid) + p.count(kInactive), fluid);
  EXPECT_LE(p.count(kInactive), fluid / 100);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] == kInactive) {
      EXPECT_FALSE(inside_domain(p.position[i], c.physics)) << "particle id " << p.id[i];
    }
  }
}

}  // namespace
}  // namespace mps

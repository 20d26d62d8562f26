// Physical and numerical parameters of a run, as read from a case file.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace mps {

// The weight functions (physics/pair_terms.hpp). The gradient form and the collision
// are keys of their own (physics.pressure_gradient, physics.collision), with the same
// defaults for both schemes (PhysicsParams).
enum class Scheme {
  kPFlow,     // seed paper: w = re/r + r/re - 2, gradient weight re/r - r/re
  kTextbook,  // Koshizuka's textbook: w = re/r - 1 for every operator
};

// What the pressure gradient sums over each pair (docs/physics.md section 5).
enum class GradientForm {
  kSum,      // P_i + P_j: the paper's eq. 7; conserves momentum, but near a free surface
             // the missing neighbours turn 2 P_i into a push along the surface's normal
  kMinimum,  // P_j - min P around i: Koshizuka & Oka (1996), the textbook's
};

// A correction applied to the pressure gradient's form (docs/physics.md section 11).
enum class GradientCorrection {
  kNone,    // the form as it is (default)
  kMatrix,  // times the inverse of the neighbours' second moment, the corrective matrix of
            // Khayyer & Gotoh (2011): exact for a linear pressure on any arrangement
};

// Pressure of wall and dummy particles (docs/physics.md section 3).
enum class WallPressure {
  kNumberDensity,  // from their own number density, as fluid; dummies carry 0 (default)
  kExtrapolated,   // the fluid around them continued into the wall (Adami et al. 2012);
                   // dummies then carry it too and join the pressure gradient
};

// Pressure written to snapshots and seen by probes (the step always uses the raw field).
enum class OutputPressure {
  kRaw,       // the equation of state's value (default)
  kSmoothed,  // kernel-weighted mean over the neighbours (docs/physics.md section 3)
};

// What the fluid's pressure comes from (docs/physics.md section 12).
enum class DensityModel {
  kNumberDensity,  // the equation of state of the particles' number density (the paper's)
  kContinuity,     // of rho / rho0 evolved by the continuity equation with a diffusive
                   // term (delta-SPH's, Molteni & Colagrossi 2009, in MPS operators)
};

// Particle shifting after the corrector (docs/physics.md section 10).
enum class Shifting {
  kNone,     // particles move with the flow only (default)
  kFickian,  // a Fickian shift down the particle concentration's gradient (Lind et al. 2012)
};

// How several ranks share the bucket grid ([parallel] decomposition, src/mpi).
enum class DecompositionKind {
  kBisection,  // boxes by recursive coordinate bisection of the work along x, y (z) (default)
  kSlabs,      // slabs of bucket columns along x
};

// What a halo exchange moves through the host ([parallel] halo, src/mpi).
enum class HaloPath {
  kSlots,             // only the values of the halo's slots, the halo rebuilt when the sort is due;
                      // a stage's sent slots computed first, their values travelling while the rest
                      // computes (where the backend can split a stage: the GPU's list and thread
                      // engines)
  kSlotsAfterStages,  // the same values, sent once each stage is whole (the path before
                      // the overlap, kept to compare against)
  kState,             // the whole local state at every exchange, the halo rebuilt every step (the
                      // earliest path, kept to compare against)
};

using Vec3d = std::array<double, 3>;

// Prescribed rigid motion of one solid ([[motion]], cases/README.md "Moving solids"):
// a displacement d(t) and a rotation angle theta(t) about `axis` through `centre`
// (the centre moves with d). Both are taken relative to their value at t = 0, so the
// generated geometry is the pose at t = 0 and nothing jumps at the first step.
struct MotionSpec {
  enum class Kind {
    kSine,   // d = A sin(2 pi f tau + phase), theta = Theta sin(2 pi f tau + phase)
    kTable,  // d and theta interpolated linearly in a time table
  };
  std::string solid = "tank";
  int body = 0;  // ParticleSet::body of its wall and dummy particles
  Kind kind = Kind::kSine;
  Vec3d amplitude = {0, 0, 0};    // [m]
  double frequency = 0;           // [Hz]
  double phase = 0;               // [rad]
  double rotation_amplitude = 0;  // [rad]
  Vec3d axis = {0, 0, 1};         // unit vector (2D: z)
  Vec3d centre = {0, 0, 0};       // [m] a point of the rotation axis at t = 0
  // kTable: times (increasing) with their displacements and angles [rad].
  std::vector<double> table_time;
  std::vector<Vec3d> table_displacement;
  std::vector<double> table_angle;
  // tau = min(t, stop) - start (no motion before start, held after stop); the motion
  // is multiplied by (1 - cos(pi tau / ramp)) / 2 while tau < ramp.
  double start = 0, stop = 1e300, ramp = 0;  // [s]
  int line = 0;                              // where the case file declares it
};

struct PhysicsParams {
  int dim = 3;
  Scheme scheme = Scheme::kPFlow;
  double l0 = 0.01;         // initial particle spacing [m]
  double re_density = 2.1;  // influence radii, in units of l0
  double re_gradient = 2.1;
  double re_laplacian = 2.1;
  double rho = 1000.0;            // fluid density [kg/m^3]
  double nu = 1e-6;               // kinematic viscosity [m^2/s]
  double sound_speed = 20.0;      // c [m/s]
  Vec3d gravity = {0, 0, -9.81};  // [m/s^2]
  bool clip_negative_pressure = true;
  // Both schemes default to the minimum form with collision: it wins the validation
  // checks against the paper's sum (docs/validation.md); pressure_gradient = "sum" with
  // collision = false is the paper's printed p-flow scheme.
  GradientForm gradient_form = GradientForm::kMinimum;  // physics.pressure_gradient
  GradientCorrection gradient_correction =
      GradientCorrection::kNone;  // physics.gradient_correction
  WallPressure wall_pressure = WallPressure::kNumberDensity;
  OutputPressure output_pressure = OutputPressure::kRaw;      // output.pressure
  bool collision = true;                                      // physics.collision
  double restitution = 0.2;                                   // collision: e
  double collision_distance = 0.9;                            // collision: in units of l0
  DensityModel density_model = DensityModel::kNumberDensity;  // physics.density_model
  double density_diffusion = 0.1;       // delta of the continuity model's diffusive term
  Shifting shifting = Shifting::kNone;  // physics.shifting
  double shifting_coefficient = 0.05;   // C_s of dr = -C_s l0^2 grad C_i
  double shifting_limit = 0.1;          // largest shift per step, in l0
  // Time step: fixed when dt_fixed > 0, else min(cfl l0 / u_max, acoustic l0 / c, dt_max).
  double dt_fixed = 0.0;
  double cfl = 0.1;
  double acoustic = 0.2;
  double dt_max = 1e-3;
  // Buckets are (largest radius) * (1 + bucket_skin) wide. Engines sort by bucket every
  // step, the CFL limit keeping the step's moves inside the skin, except the GPU list
  // engine, which keeps its order and lists until a pair could have closed the skin.
  double bucket_skin = 0.1;
  // False when the case leaves time.bucket_skin out: the engine may then choose its own
  // (src/solver/engine_table.hpp: the GPU list engine rebuilds less often with more).
  bool bucket_skin_given = false;
  Vec3d domain_min = {0, 0, 0};  // particles leaving this box become inactive
  Vec3d domain_max = {0, 0, 0};
  std::vector<MotionSpec> motions;  // prescribed motion of solids, at most one per body
};

// A probe of the case ([[probe]]), sampled into OUT/probes.csv (src/app/probes.hpp).
struct ProbeSpec {
  enum class Kind {
    kPressure,  // kernel-weighted fluid pressure around a point [Pa]
    kGauge,     // free-surface elevation at a horizontal position [m]
    kFront,     // leading edge of the water along +x [m] (a dam break's surge front)
    kEnergy,    // kinetic energy of the fluid [J] (2D: per metre of depth)
    kForce,     // pressure force of the fluid on a solid [N] (src/app/solid_force.hpp)
    kMoment,    // its moment about `position` [N m]
  };
  std::string name;
  Kind kind = Kind::kPressure;
  Vec3d position = {0, 0, 0};  // pressure: the point; gauge: x (2D) or x, y (3D)
  double radius = 0;           // [m] the particles that count
  bool segment = false;        // pressure: averaged along the segment position..to
  Vec3d to = {0, 0, 0};
  bool front_of_all = false;  // front: every fluid particle counts, not only the body's
  int line = 0;               // where the case file declares it
  // force, moment: the solid (its body id), the component (0 x, 1 y, 2 z) and the box
  // its wall particles that count lie in.
  std::string solid = "tank";
  int body = 0;
  int component = 0;
  Vec3d box_min = {-1e300, -1e300, -1e300}, box_max = {1e300, 1e300, 1e300};
};

// Whether this build writes the output of several ranks with parallel HDF5.
#ifdef MPS_HAVE_PARALLEL_HDF5
inline constexpr bool kHaveParallelHdf5 = true;
#else
inline constexpr bool kHaveParallelHdf5 = false;
#endif

struct RunParams {
  double end_time = 1.0;          // [s]
  double output_interval = 0.02;  // [s] of physical time between snapshots
  long max_steps = -1;            // < 0: no limit
  double probe_interval = 0;      // [s] between probe samples
  std::vector<ProbeSpec> probes;
  DecompositionKind decomposition = DecompositionKind::kBisection;
  bool decomposition_given = false;  // the case (or --set) names it
  HaloPath halo = HaloPath::kSlots;
  bool halo_given = false;
  // Decomposed runs: every rank writes its own particles into each snapshot and
  // checkpoint (parallel HDF5) instead of gathering them to rank 0. True where the
  // build has parallel HDF5; asking for it elsewhere is a case error.
  bool parallel_hdf5 = kHaveParallelHdf5;
  bool parallel_hdf5_given = false;
};

inline const char* to_string(Scheme s) {
  return s == Scheme::kPFlow ? "pflow" : "textbook";
}
inline const char* to_string(GradientForm g) {
  return g == GradientForm::kSum ? "sum" : "minimum";
}
inline const char* to_string(GradientCorrection g) {
  return g == GradientCorrection::kNone ? "none" : "matrix";
}
inline const char* to_string(OutputPressure o) {
  return o == OutputPressure::kRaw ? "raw" : "smoothed";
}
inline const char* to_string(DensityModel d) {
  return d == DensityModel::kNumberDensity ? "number_density" : "continuity";
}
inline const char* to_string(Shifting s) {
  return s == Shifting::kNone ? "none" : "fickian";
}
inline const char* to_string(DecompositionKind d) {
  return d == DecompositionKind::kBisection ? "bisection" : "slabs";
}
inline const char* to_string(HaloPath h) {
  switch (h) {
    case HaloPath::kSlots:
      return "slots";
    case HaloPath::kSlotsAfterStages:
      return "slots-after-stages";
    case HaloPath::kState:
      break;
  }
  return "state";
}
inline const char* to_string(WallPressure w) {
  return w == WallPressure::kNumberDensity ? "density" : "extrapolated";
}

}  // namespace mps

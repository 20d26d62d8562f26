// Case files: a small TOML subset that describes a run and generates its particles.
#pragma once

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "mps/params.hpp"
#include "mps/particles.hpp"

namespace mps {

// A bad case file or override. what() reads "FILE:LINE: key 'K': reason".
class CaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Case {
  std::string name;         // [case] name
  std::string source_path;  // file it was read from ("<string>" for parse_case)
  std::string text;         // the file's text, overrides appended as comments
  PhysicsParams physics;
  RunParams run;
  ParticleSet particles;     // generated initial state, ids 0..N-1
  double column_width = 0;   // dam-break column width a [m] (0 when no column), for diagnostics
  double column_height = 0;  // initial fluid height [m]
  double wall_face_x = 0;    // x of the tank's inner wall face behind the column [m]
  double floor_z = 0;        // height of the tank's inner floor face [m] (y in 2D)
  // Solid names by body id (ParticleSet::body): [0] is "tank", then each [[solid]] in
  // declaration order (ids 1, 2, ...). [[motion]] and force probes refer to these names.
  std::vector<std::string> body_names{"tank"};
};

// Whether a parsed case generates its particles (a restart takes them from the checkpoint).
enum class Particles { kGenerate, kNone };

// What a case's particles may take: a ceiling on their count, and the host memory a
// particle costs the run that reads the case. A case whose particles would not fit this
// machine's memory is refused before they are made. Measured peaks (profiling/RESULTS.md,
// sixteenth session): a CPU run 324 bytes a particle (obstacle3d, 4.8M), a GPU run 262
// (96M, written snapshots included); a quarter more is asked for.
struct ParticleBudget {
  static constexpr double kCpuRunBytes = 405;
  static constexpr double kGpuRunBytes = 330;
  std::size_t max_particles = std::numeric_limits<std::size_t>::max();
  double host_bytes_per_particle = kCpuRunBytes;
};

// Reads, validates and generates a case. overrides are "key=value" strings with
// dotted keys ("fluid.size=[0.1,0.1,0.2]", "physics.sound_speed=15").
Case load_case(const std::string& path, const std::vector<std::string>& overrides = {},
               const ParticleBudget& budget = {});
Case parse_case(const std::string& text, const std::string& path,
                const std::vector<std::string>& overrides = {},
                Particles particles = Particles::kGenerate);

}  // namespace mps

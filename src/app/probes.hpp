// Probes of a case ([[probe]] tables): values sampled from the particles at the case's
// probe interval and written as one CSV per run, OUT/probes.csv. The formulas are in
// cases/README.md ("Probes").
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "mps/params.hpp"
#include "mps/particles.hpp"

namespace mps {

// The value of one probe on a set of particles (all of the run's); NaN where no fluid
// particle is near enough.
double probe_value(const ProbeSpec& probe, const ParticleSet& p, const PhysicsParams& physics,
                   double rho);

// "pressure [Pa]" and the like: the CSV column of a probe.
std::string probe_column(const ProbeSpec& probe);

class ProbeRecorder {
 public:
  // append: a restart continuing the folder adds rows to the file it finds.
  ProbeRecorder(const std::string& path, const std::vector<ProbeSpec>& probes,
                const PhysicsParams& physics, bool append);
  void sample(double time, const ParticleSet& all);
  // "p1 1234.5 Pa, gauge 0.1 m" for the log (the last row).
  std::string last_values() const;

 private:
  std::vector<ProbeSpec> probes_;
  PhysicsParams physics_;
  std::ofstream out_;
  std::vector<double> last_;
};

}  // namespace mps

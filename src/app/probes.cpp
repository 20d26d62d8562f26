#include "app/probes.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "app/solid_force.hpp"
#include "app/surge_front.hpp"
#include "mps/io.hpp"

namespace mps {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The box [lo, hi] grown by a little more than R on the axes the case uses: a particle
// outside it lies at R or more from every point of [lo, hi], so a probe skips it
// without the distances (the same sums: it would add zero weight), which keeps a
// sample of many probes over millions of particles cheap.
struct Reach {
  double lo[3], hi[3];
  Reach(const double* a, const double* b, double R, int dim) {
    const double grown = R * (1 + 1e-6);
    for (int k = 0; k < 3; ++k) {
      const bool used = k < dim;
      lo[k] = used ? std::min(a[k], b[k]) - grown : -std::numeric_limits<double>::infinity();
      hi[k] = used ? std::max(a[k], b[k]) + grown : std::numeric_limits<double>::infinity();
    }
  }
  bool excludes(const Vec3& r) const {
    return double(r.x) <= lo[0] || double(r.x) >= hi[0] || double(r.y) <= lo[1] ||
           double(r.y) >= hi[1] || double(r.z) <= lo[2] || double(r.z) >= hi[2];
  }
};

// The vertical axis: y in 2D, z in 3D.
double vertical(const Vec3& r, int dim) {
  return dim == 2 ? double(r.y) : double(r.z);
}

// p = sum_j w_j P_j / sum_j w_j over fluid j with r_j < R, w = 1 - r/R: a weighted
// mean that the particles nearest the point dominate and that is exact for a pressure
// linear in space where the particles lie symmetrically around the point.
double pressure_at(const ProbeSpec& s, const ParticleSet& p, int dim) {
  const Reach reach(s.position.data(), s.position.data(), s.radius, dim);
  double sum_w = 0, sum_wp = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid || reach.excludes(p.position[i])) continue;
    const double dx = p.position[i].x - s.position[0], dy = p.position[i].y - s.position[1];
    const double dz = dim == 3 ? p.position[i].z - s.position[2] : 0.0;
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (r >= s.radius) continue;
    const double w = 1 - r / s.radius;
    sum_w += w;
    sum_wp += w * double(p.pressure[i]);
  }
  return sum_w > 0 ? sum_wp / sum_w : kNaN;
}

// Along a segment: sample points s_m at most l0/4 apart (both ends included), each
// fluid particle weighted by W_j = sum_m max(0, 1 - |r_j - s_m| / R), and
// p = sum_j W_j P_j / sum_j W_j: the point probe's mean, averaged over the segment.
double pressure_along(const ProbeSpec& s, const ParticleSet& p, int dim, double l0) {
  double length2 = 0;
  for (int k = 0; k < 3; ++k) length2 += (s.to[k] - s.position[k]) * (s.to[k] - s.position[k]);
  const int samples =
      1 + std::max(1, static_cast<int>(std::ceil(std::sqrt(length2) / (0.25 * l0))));
  const Reach reach(s.position.data(), s.to.data(), s.radius, dim);
  double sum_w = 0, sum_wp = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid || reach.excludes(p.position[i])) continue;
    const double x[3] = {p.position[i].x, p.position[i].y,
                         dim == 3 ? double(p.position[i].z) : 0.0};
    double w = 0;
    for (int m = 0; m < samples; ++m) {
      const double f = static_cast<double>(m) / (samples - 1);
      double r2 = 0;
      for (int k = 0; k < dim; ++k) {
        const double d = x[k] - (s.position[k] + f * (s.to[k] - s.position[k]));
        r2 += d * d;
      }
      const double r = std::sqrt(r2);
      if (r < s.radius) w += 1 - r / s.radius;
    }
    sum_w += w;
    sum_wp += w * double(p.pressure[i]);
  }
  return sum_w > 0 ? sum_wp / sum_w : kNaN;
}

// The highest fluid particle within R of the gauge's vertical line, plus half a spacing
// (the particle's own extent): the free surface there.
double surface_at(const ProbeSpec& s, const ParticleSet& p, int dim, double l0) {
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] != kFluid) continue;
    const double dx = p.position[i].x - s.position[0];
    const double dy = dim == 3 ? p.position[i].y - s.position[1] : 0.0;
    if (dx * dx + dy * dy >= s.radius * s.radius) continue;
    top = std::max(top, vertical(p.position[i], dim));
  }
  return std::isfinite(top) ? top + 0.5 * l0 : kNaN;
}

// E = sum_fluid m |u|^2 / 2 with m = rho l0^dim.
double kinetic_energy(const ParticleSet& p, int dim, double rho, double l0) {
  double sum = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == kFluid) sum += double(norm2(p.velocity[i]));
  return 0.5 * rho * std::pow(l0, dim) * sum;
}

const char* unit(ProbeSpec::Kind k) {
  switch (k) {
    case ProbeSpec::Kind::kPressure:
      return "Pa";
    case ProbeSpec::Kind::kGauge:
    case ProbeSpec::Kind::kFront:
      return "m";
    case ProbeSpec::Kind::kForce:
      return "N";
    case ProbeSpec::Kind::kMoment:
      return "N m";
    case ProbeSpec::Kind::kEnergy:
      break;
  }
  return "J";
}

}  // namespace

double probe_value(const ProbeSpec& probe, const ParticleSet& p, const PhysicsParams& physics,
                   double rho) {
  switch (probe.kind) {
    case ProbeSpec::Kind::kPressure:
      return probe.segment ? pressure_along(probe, p, physics.dim, physics.l0)
                           : pressure_at(probe, p, physics.dim);
    case ProbeSpec::Kind::kGauge:
      return surface_at(probe, p, physics.dim, physics.l0);
    case ProbeSpec::Kind::kFront:
      return probe.front_of_all ? leading_particle(p, physics.l0) : surge_front(p, physics.l0);
    case ProbeSpec::Kind::kForce:
      return solid_load(probe, p, physics).force[probe.component];
    case ProbeSpec::Kind::kMoment:
      return solid_load(probe, p, physics).moment[probe.component];
    case ProbeSpec::Kind::kEnergy:
      break;
  }
  return kinetic_energy(p, physics.dim, rho, physics.l0);
}

std::string probe_column(const ProbeSpec& probe) {
  return probe.name + " [" + unit(probe.kind) + "]";
}

ProbeRecorder::ProbeRecorder(const std::string& path, const std::vector<ProbeSpec>& probes,
                             const PhysicsParams& physics, bool append)
    : probes_(probes), physics_(physics) {
  const bool had_rows = append && std::ifstream(path).good();
  out_.open(path, append ? std::ios::app : std::ios::trunc);
  if (!out_) throw IoError("probes '" + path + "': cannot write");
  out_ << std::setprecision(9);
  if (had_rows) return;
  out_ << "time [s]";
  for (const ProbeSpec& s : probes_) out_ << "," << probe_column(s);
  out_ << "\n";
}

void ProbeRecorder::sample(double time, const ParticleSet& all) {
  last_.clear();
  out_ << time;
  for (const ProbeSpec& s : probes_) {
    last_.push_back(probe_value(s, all, physics_, physics_.rho));
    out_ << ",";
    if (std::isfinite(last_.back())) out_ << last_.back();
  }
  out_ << "\n" << std::flush;
  if (!out_) throw IoError("probes: cannot write");
}

std::string ProbeRecorder::last_values() const {
  std::ostringstream o;
  for (std::size_t k = 0; k < last_.size(); ++k)
    o << (k ? ", " : "") << probes_[k].name << " " << last_[k] << " " << unit(probes_[k].kind);
  return o.str();
}

}  // namespace mps

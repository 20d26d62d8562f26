#include "case/case_loader.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string_view>
#include <utility>

#include "case/case_document.hpp"
#include "case/fluid_jitter.hpp"
#include "case/generator.hpp"
#include "case/hydrostatic_start.hpp"
#include "case/particle_file.hpp"
#include "geometry/lattice_fill.hpp"
#include "geometry/shapes.hpp"
#include "geometry/stl_mesh.hpp"
#include "motion/body_pose.hpp"

namespace mps {
namespace {

using casefile::Value;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxParticleIndex = static_cast<double>(std::numeric_limits<std::int32_t>::max());
constexpr double kDefaultRadius = 2.1;

struct Key {
  const char* section;
  const char* name;
};

std::string dotted(Key k) {
  return std::string(k.section) + "." + k.name;
}

struct SectionSchema {
  const char* name;
  std::vector<std::string_view> keys;
};

// Every key a case file may hold; anything else is a typo worth an error.
const std::vector<SectionSchema>& schema() {
  static const std::vector<SectionSchema> sections = {
      {"case", {"name", "dim", "scheme"}},
      {"particles",
       {"spacing", "lattice_offset", "file", "initial_pressure", "jitter", "jitter_seed"}},
      {"physics",
       {"density", "viscosity", "sound_speed", "gravity", "radius_density", "radius_gradient",
        "radius_laplacian", "clip_negative_pressure", "pressure_gradient", "gradient_correction",
        "wall_pressure", "restitution", "collision", "collision_distance", "shifting",
        "shifting_coefficient", "shifting_limit", "density_model", "density_diffusion"}},
      {"time", {"end", "dt", "cfl", "acoustic", "dt_max", "bucket_skin"}},
      {"output", {"interval", "probe_interval", "pressure", "parallel_hdf5"}},
      {"tank", {"interior", "wall_layers", "dummy_layers", "piston"}},
      {"fluid", {"origin", "size", "velocity"}},
      {"domain", {"min", "max"}},
      {"parallel", {"decomposition", "halo"}},
  };
  return sections;
}

std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

// An allowed interval of numbers; infinite ends are open.
struct Range {
  double lo = -kInf;
  bool lo_closed = false;
  double hi = kInf;
  bool hi_closed = false;

  bool contains(double v) const {
    return (lo_closed ? v >= lo : v > lo) && (hi_closed ? v <= hi : v < hi);
  }

  std::string describe() const {
    if (hi == kInf) return std::string("must be ") + (lo_closed ? ">= " : "> ") + format_number(lo);
    if (lo == -kInf)
      return std::string("must be ") + (hi_closed ? "<= " : "< ") + format_number(hi);
    return std::string("must be in ") + (lo_closed ? "[" : "(") + format_number(lo) + ", " +
           format_number(hi) + (hi_closed ? "]" : ")");
  }
};

constexpr Range kAnyNumber{};
constexpr Range kPositive{0, false, kInf, false};
constexpr Range kNonNegative{0, true, kInf, false};
constexpr Range kUnitExcludingZero{0, false, 1, true};
constexpr Range kUnitClosed{0, true, 1, true};
constexpr Range kAtLeastOne{1, true, kInf, false};

// Typed, range-checked access to a parsed document; every error names where the value
// came from and its dotted key.
class CaseReader {
 public:
  explicit CaseReader(const casefile::Document& doc) : doc_(doc) {}

  const Value* find(Key k) const {
    const auto section = doc_.sections.find(k.section);
    if (section == doc_.sections.end()) return nullptr;
    const auto value = section->second.values.find(k.name);
    return value == section->second.values.end() ? nullptr : &value->second;
  }

  std::string where(const Value& v) const {
    return v.origin.empty() ? doc_.path + ":" + std::to_string(v.line) : v.origin;
  }

  [[noreturn]] void fail(Key k, const Value& v, const std::string& reason) const {
    throw CaseError(where(v) + ": key '" + dotted(k) + "': " + reason);
  }

  [[noreturn]] void fail_missing(Key k) const {
    const auto section = doc_.sections.find(k.section);
    const bool in_file = section != doc_.sections.end() && section->second.line > 0;
    const int line = in_file ? section->second.line : 1;
    throw CaseError(doc_.path + ":" + std::to_string(line) + ": key '" + dotted(k) +
                    "': required key is missing");
  }

  double number(Key k, Range range, std::optional<double> fallback = {}) const {
    const Value* v = lookup(k, fallback.has_value());
    if (v == nullptr) return *fallback;
    expect_kind(k, *v, Value::Kind::kNumber);
    if (!range.contains(v->number)) fail(k, *v, range.describe() + " (got " + v->text + ")");
    return v->number;
  }

  long integer(Key k, Range range, std::optional<long> fallback = {}) const {
    const Value* v = lookup(k, fallback.has_value());
    if (v == nullptr) return *fallback;
    expect_kind(k, *v, Value::Kind::kNumber);
    if (!v->is_integer) fail(k, *v, "must be an integer (got " + v->text + ")");
    if (!range.contains(v->number)) fail(k, *v, range.describe() + " (got " + v->text + ")");
    if (std::fabs(v->number) > kMaxParticleIndex)
      fail(k, *v, "is out of range (got " + v->text + ")");
    return static_cast<long>(v->number);
  }

  bool boolean(Key k, bool fallback) const {
    const Value* v = lookup(k, true);
    if (v == nullptr) return fallback;
    expect_kind(k, *v, Value::Kind::kBool);
    return v->boolean;
  }

  std::string string(Key k) const {
    const Value* v = lookup(k, false);
    expect_kind(k, *v, Value::Kind::kString);
    if (v->string.empty()) fail(k, *v, "must not be empty");
    return v->string;
  }

  std::string string(Key k, const std::string& fallback) const {
    const Value* v = lookup(k, true);
    if (v == nullptr) return fallback;
    expect_kind(k, *v, Value::Kind::kString);
    return v->string;
  }

  // An array of dim numbers; in 2D the third component is 0.
  Vec3d vector(Key k, int dim, Range element, std::optional<Vec3d> fallback = {}) const {
    const Value* v = lookup(k, fallback.has_value());
    if (v == nullptr) return *fallback;
    expect_kind(k, *v, Value::Kind::kArray);
    if (v->array.size() != static_cast<std::size_t>(dim)) {
      fail(k, *v, "must be an array of " + std::to_string(dim) + " numbers (got " + v->text + ")");
    }
    Vec3d out{0, 0, 0};
    for (int i = 0; i < dim; ++i) {
      if (!element.contains(v->array[i])) {
        fail(k, *v, "every element " + element.describe() + " (got " + v->text + ")");
      }
      out[i] = v->array[i];
    }
    return out;
  }

 private:
  // The value, nullptr when absent but optional; a missing required key throws.
  const Value* lookup(Key k, bool optional) const {
    const Value* v = find(k);
    if (v == nullptr && !optional) fail_missing(k);
    return v;
  }

  void expect_kind(Key k, const Value& v, Value::Kind kind) const {
    if (v.kind == kind) return;
    fail(k, v,
         std::string("must be ") + casefile::kind_name(kind) + " (got " +
             casefile::kind_name(v.kind) + ": " + v.text + ")");
  }

  const casefile::Document& doc_;
};

const char* axis_name(int axis) {
  return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return std::string(s.substr(first, last - first + 1));
}

bool is_bare_key(std::string_view s) {
  if (s.empty()) return false;
  for (const char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '_' && c != '-') return false;
  }
  return true;
}

// "section.key=value" replaces or adds that key; its errors point at the --set.
void apply_override(casefile::Document& doc, const std::string& setting) {
  const std::string origin = "--set '" + setting + "'";
  const std::size_t equals = setting.find('=');
  const std::string key = trim(std::string_view(setting).substr(0, equals));
  const std::size_t dot = key.find('.');
  if (equals == std::string::npos || dot == std::string::npos ||
      !is_bare_key(std::string_view(key).substr(0, dot)) ||
      !is_bare_key(std::string_view(key).substr(dot + 1))) {
    throw CaseError(origin + ": expected section.key=value");
  }
  Value value = casefile::parse_value(std::string_view(setting).substr(equals + 1),
                                      origin + ": key '" + key + "': ", 0);
  value.origin = origin;
  doc.sections[key.substr(0, dot)].values.insert_or_assign(key.substr(dot + 1), std::move(value));
}

void check_known_keys(const casefile::Document& doc, const CaseReader& reader) {
  for (const auto& [section_name, section] : doc.sections) {
    const SectionSchema* known = nullptr;
    for (const SectionSchema& s : schema()) {
      if (section_name == s.name) known = &s;
    }
    if (known == nullptr) {
      // A section that only an override created has no line of its own.
      const std::string where = section.line > 0 ? doc.path + ":" + std::to_string(section.line)
                                                 : reader.where(section.values.begin()->second);
      throw CaseError(where + ": unknown section [" + section_name + "]");
    }
    for (const auto& [key, value] : section.values) {
      bool found = false;
      for (const std::string_view k : known->keys) found = found || k == key;
      if (!found) {
        throw CaseError(reader.where(value) + ": key '" + section_name + "." + key +
                        "': unknown key");
      }
    }
  }
}

// A key naming one of a few choices, each an enum value: the one it names (the default's
// name where it is absent), or an error listing the names.
template <class E>
E read_choice(const CaseReader& r, const Key& key, E fallback,
              std::initializer_list<std::pair<const char*, E>> choices) {
  const std::string name = r.string(key, to_string(fallback));
  std::string names;
  std::size_t k = 0;
  for (const auto& [text, value] : choices) {
    if (name == text) return value;
    names += k == 0 ? "" : k + 1 == choices.size() ? " or " : ", ";
    names.append("\"").append(text).append("\"");
    ++k;
  }
  r.fail(key, *r.find(key), "must be " + names + " (got \"" + name + "\")");
}

Scheme read_scheme(const CaseReader& r) {
  return read_choice(r, {"case", "scheme"}, Scheme::kPFlow,
                     {{"pflow", Scheme::kPFlow}, {"textbook", Scheme::kTextbook}});
}

GradientForm read_gradient_form(const CaseReader& r) {
  return read_choice(r, {"physics", "pressure_gradient"}, PhysicsParams{}.gradient_form,
                     {{"sum", GradientForm::kSum}, {"minimum", GradientForm::kMinimum}});
}

GradientCorrection read_gradient_correction(const CaseReader& r) {
  return read_choice(
      r, {"physics", "gradient_correction"}, PhysicsParams{}.gradient_correction,
      {{"none", GradientCorrection::kNone}, {"matrix", GradientCorrection::kMatrix}});
}

WallPressure read_wall_pressure(const CaseReader& r) {
  return read_choice(
      r, {"physics", "wall_pressure"}, WallPressure::kNumberDensity,
      {{"density", WallPressure::kNumberDensity}, {"extrapolated", WallPressure::kExtrapolated}});
}

Shifting read_shifting(const CaseReader& r) {
  return read_choice(r, {"physics", "shifting"}, PhysicsParams{}.shifting,
                     {{"none", Shifting::kNone}, {"fickian", Shifting::kFickian}});
}

DensityModel read_density_model(const CaseReader& r) {
  return read_choice(r, {"physics", "density_model"}, PhysicsParams{}.density_model,
                     {{"number_density", DensityModel::kNumberDensity},
                      {"continuity", DensityModel::kContinuity}});
}

OutputPressure read_output_pressure(const CaseReader& r) {
  return read_choice(r, {"output", "pressure"}, OutputPressure::kRaw,
                     {{"raw", OutputPressure::kRaw}, {"smoothed", OutputPressure::kSmoothed}});
}

// [output] parallel_hdf5: never ignored; true needs a build with parallel HDF5.
void read_parallel_hdf5(const CaseReader& r, RunParams& run) {
  const Key key{"output", "parallel_hdf5"};
  run.parallel_hdf5_given = r.find(key) != nullptr;
  run.parallel_hdf5 = r.boolean(key, kHaveParallelHdf5);
  if (run.parallel_hdf5 && !kHaveParallelHdf5)
    r.fail(key, *r.find(key),
           "this build's HDF5 is serial (or MPI is off), so the ranks gather snapshots to rank "
           "0; parallel HDF5 needs MPI and a parallel HDF5 library (Debian: libhdf5-openmpi-dev, "
           "configure with -DMPS_HDF5_PARALLEL=ON), or leave the key out");
}

// [particles] initial_pressure: "zero" (the lattice as generated, n = n0) or
// "hydrostatic" (each fluid column compressed to rho g h, hydrostatic_start.hpp).
bool read_hydrostatic_start(const CaseReader& r) {
  const Key key{"particles", "initial_pressure"};
  const std::string name = r.string(key, "zero");
  if (name == "zero") return false;
  if (name == "hydrostatic") {
    if (r.find({"particles", "file"}) != nullptr)
      r.fail(key, *r.find(key),
             "a hydrostatic start compresses generated fluid; particles "
             "from a file start as given");
    return true;
  }
  r.fail(key, *r.find(key), "must be \"zero\" or \"hydrostatic\" (got \"" + name + "\")");
}

// [particles] jitter (a fraction of l0, below half of it so that no two particles can
// meet) and jitter_seed: the generated fluid moved off its lattice (fluid_jitter.hpp).
// Returns the amplitude (0: none) and sets seed.
struct Jitter {
  double amplitude = 0;  // [l0]; 0: the lattice as generated
  unsigned seed = 1;
};

Jitter read_jitter(const CaseReader& r) {
  const Key key{"particles", "jitter"}, seed_key{"particles", "jitter_seed"};
  const double amplitude = r.number(key, Range{0, true, 0.5, false}, 0.0);
  const auto seed =
      static_cast<unsigned>(r.integer(seed_key, Range{0, true, 4294967295.0, true}, 1));
  if (r.find(seed_key) != nullptr && r.find(key) == nullptr)
    r.fail(seed_key, *r.find(seed_key), "a seed without [particles] jitter moves nothing");
  if (amplitude > 0 && r.find({"particles", "file"}) != nullptr)
    r.fail(key, *r.find(key), "jitter moves generated fluid; particles from a file start as given");
  return {amplitude, seed};
}

void read_parallel(const CaseReader& r, RunParams& run) {
  const Key key{"parallel", "decomposition"};
  run.decomposition_given = r.find(key) != nullptr;
  run.decomposition = read_choice(
      r, key, DecompositionKind::kBisection,
      {{"bisection", DecompositionKind::kBisection}, {"slabs", DecompositionKind::kSlabs}});
  const Key halo{"parallel", "halo"};
  run.halo_given = r.find(halo) != nullptr;
  run.halo = read_choice(r, halo, HaloPath::kSlots,
                         {{"slots", HaloPath::kSlots},
                          {"slots-after-stages", HaloPath::kSlotsAfterStages},
                          {"state", HaloPath::kState}});
}

int read_dim(const CaseReader& r) {
  const Key key{"case", "dim"};
  const long dim = r.integer(key, kAnyNumber);
  if (dim != 2 && dim != 3)
    r.fail(key, *r.find(key), "must be 2 or 3 (got " + std::to_string(dim) + ")");
  return static_cast<int>(dim);
}

// Radii are in units of l0; below one spacing a particle would see no neighbour.
double read_radius(const CaseReader& r, const char* name) {
  const Key key{"physics", name};
  const double radius = r.number(key, kAnyNumber, kDefaultRadius);
  if (radius < 1.0) {
    r.fail(key, *r.find(key), "radius smaller than spacing (got " + r.find(key)->text + ")");
  }
  return radius;
}

void read_physics(const CaseReader& r, PhysicsParams& p) {
  p.scheme = read_scheme(r);
  p.l0 = r.number({"particles", "spacing"}, kPositive);
  p.rho = r.number({"physics", "density"}, kPositive, 1000.0);
  p.nu = r.number({"physics", "viscosity"}, kNonNegative, 1e-6);
  p.sound_speed = r.number({"physics", "sound_speed"}, kPositive);
  p.gravity = r.vector({"physics", "gravity"}, p.dim, kAnyNumber);
  p.re_density = read_radius(r, "radius_density");
  p.re_gradient = read_radius(r, "radius_gradient");
  p.re_laplacian = read_radius(r, "radius_laplacian");
  p.clip_negative_pressure = r.boolean({"physics", "clip_negative_pressure"}, true);
  p.gradient_form = read_gradient_form(r);
  p.gradient_correction = read_gradient_correction(r);
  p.wall_pressure = read_wall_pressure(r);
  p.restitution = r.number({"physics", "restitution"}, kUnitClosed, 0.2);
  p.collision = r.boolean({"physics", "collision"}, PhysicsParams{}.collision);
  p.collision_distance = r.number({"physics", "collision_distance"}, kUnitExcludingZero, 0.9);
  const PhysicsParams defaults;
  p.shifting = read_shifting(r);
  p.shifting_coefficient =
      r.number({"physics", "shifting_coefficient"}, kPositive, defaults.shifting_coefficient);
  p.shifting_limit =
      r.number({"physics", "shifting_limit"}, kUnitExcludingZero, defaults.shifting_limit);
  p.density_model = read_density_model(r);
  p.density_diffusion =
      r.number({"physics", "density_diffusion"}, kNonNegative, defaults.density_diffusion);
}

void read_time(const CaseReader& r, PhysicsParams& p, RunParams& run) {
  run.end_time = r.number({"time", "end"}, kPositive);
  p.dt_fixed = r.number({"time", "dt"}, kNonNegative, 0.0);
  p.cfl = r.number({"time", "cfl"}, kUnitExcludingZero, 0.1);
  p.acoustic = r.number({"time", "acoustic"}, kUnitExcludingZero, 0.2);
  p.dt_max = r.number({"time", "dt_max"}, kPositive, 1e-3);
  p.bucket_skin = r.number({"time", "bucket_skin"}, kUnitClosed, 0.1);
  p.bucket_skin_given = r.find({"time", "bucket_skin"}) != nullptr;
  run.output_interval = r.number({"output", "interval"}, kPositive, 0.02);
  run.probe_interval = r.number({"output", "probe_interval"}, kPositive, run.output_interval / 10);
  p.output_pressure = read_output_pressure(r);
  read_parallel_hdf5(r, run);
}

// A pressure probe's point (position) or wall segment (from, to).
void read_pressure_site(const CaseReader& r, int dim, ProbeSpec& s) {
  const Value* position = r.find({"probe", "position"});
  const Value* from = r.find({"probe", "from"});
  if (position != nullptr && (from != nullptr || r.find({"probe", "to"}) != nullptr))
    r.fail({"probe", "position"}, *position,
           "give a point (position) or a segment (from, to), not both");
  if (from == nullptr && r.find({"probe", "to"}) == nullptr) {
    s.position = r.vector({"probe", "position"}, dim, kAnyNumber);
    return;
  }
  s.segment = true;
  s.position = r.vector({"probe", "from"}, dim, kAnyNumber);
  s.to = r.vector({"probe", "to"}, dim, kAnyNumber);
  if (s.position == s.to)
    r.fail({"probe", "to"}, *r.find({"probe", "to"}), "the segment has no length (to = from)");
}

// [[probe]] kind "force" / "moment": the solid by name (resolved to its body id once
// the solids are known, resolve_probe_solids), the component and the box.
void read_load_probe(const CaseReader& r, const PhysicsParams& p, bool moment, ProbeSpec& s) {
  s.kind = moment ? ProbeSpec::Kind::kMoment : ProbeSpec::Kind::kForce;
  s.solid = r.string({"probe", "solid"}, "tank");
  const Key component{"probe", "component"};
  const std::string axis = r.string(component, moment && p.dim == 2 ? "z" : "x");
  s.component = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
  const bool allowed =
      moment ? (p.dim == 3 || s.component == 2) : s.component >= 0 && s.component < p.dim;
  if (!allowed)
    r.fail(component, *r.find(component),
           std::string("must be ") +
               (moment ? (p.dim == 2 ? "\"z\" in 2D" : "\"x\", \"y\" or \"z\"")
                       : (p.dim == 2 ? "\"x\" or \"y\"" : "\"x\", \"y\" or \"z\"")) +
               " (got \"" + axis + "\")");
  if (moment)
    s.position = r.vector({"probe", "position"}, p.dim, kAnyNumber, Vec3d{0, 0, 0});
  else if (r.find({"probe", "position"}))
    r.fail({"probe", "position"}, *r.find({"probe", "position"}),
           "only for kind \"moment\" (its point)");
  s.box_min = r.vector({"probe", "box_min"}, p.dim, kAnyNumber, s.box_min);
  s.box_max = r.vector({"probe", "box_max"}, p.dim, kAnyNumber, s.box_max);
  if (p.dim == 2) {
    s.box_min[2] = -1e300;
    s.box_max[2] = 1e300;
  }
  if (r.find({"probe", "radius"}))
    r.fail({"probe", "radius"}, *r.find({"probe", "radius"}),
           "not for kind \"force\" or \"moment\"");
}

// [[probe]] tables: each read through a reader of its own, so that its errors name its
// lines and keys as any section's do.
std::vector<ProbeSpec> read_probes(const casefile::Document& doc, const PhysicsParams& p) {
  for (const auto& [name, items] : doc.arrays)
    if (name != "probe" && name != "solid" && name != "fluid" && name != "motion")
      throw CaseError(doc.path + ":" + std::to_string(items.front().line) + ": unknown [[" + name +
                      "]] (arrays of tables: [[probe]], [[solid]], [[fluid]], [[motion]])");
  std::vector<ProbeSpec> probes;
  const auto found = doc.arrays.find("probe");
  if (found == doc.arrays.end()) return probes;
  for (const casefile::Section& item : found->second) {
    casefile::Document one;
    one.path = doc.path;
    one.sections["probe"] = item;
    const CaseReader r(one);
    for (const auto& [key, value] : item.values)
      if (key != "name" && key != "kind" && key != "position" && key != "radius" && key != "from" &&
          key != "to" && key != "solid" && key != "component" && key != "box_min" &&
          key != "box_max" && key != "particles")
        r.fail({"probe", "name"}, value, "unknown key '" + key + "' of a [[probe]]");
    ProbeSpec s;
    s.line = item.line;
    s.name = r.string({"probe", "name"});
    const std::string kind = r.string({"probe", "kind"});
    const int horizontal = p.dim - 1;
    if (kind == "pressure") {
      s.kind = ProbeSpec::Kind::kPressure;
      read_pressure_site(r, p.dim, s);
      s.radius = r.number({"probe", "radius"}, kPositive, p.re_density * p.l0);
    } else if (kind == "gauge") {
      s.kind = ProbeSpec::Kind::kGauge;
      s.position = r.vector({"probe", "position"}, horizontal, kAnyNumber);
      s.radius = r.number({"probe", "radius"}, kPositive, 1.5 * p.l0);
    } else if (kind == "energy") {
      s.kind = ProbeSpec::Kind::kEnergy;
    } else if (kind == "front") {
      s.kind = ProbeSpec::Kind::kFront;
      const std::string of = r.string({"probe", "particles"}, "body");
      if (of != "body" && of != "all")
        r.fail({"probe", "particles"}, *r.find({"probe", "particles"}),
               "must be \"body\" or \"all\" (got \"" + of + "\")");
      s.front_of_all = of == "all";
    } else if (kind == "force" || kind == "moment") {
      read_load_probe(r, p, kind == "moment", s);
    } else {
      r.fail({"probe", "kind"}, *r.find({"probe", "kind"}),
             "must be \"pressure\", \"gauge\", \"front\", \"energy\", \"force\" or \"moment\" "
             "(got \"" +
                 kind + "\")");
    }
    if (s.kind != ProbeSpec::Kind::kFront && r.find({"probe", "particles"}))
      r.fail({"probe", "particles"}, *r.find({"probe", "particles"}), "only for kind \"front\"");
    if (s.kind != ProbeSpec::Kind::kForce && s.kind != ProbeSpec::Kind::kMoment)
      for (const char* only : {"solid", "component", "box_min", "box_max"})
        if (r.find({"probe", only}))
          r.fail({"probe", only}, *r.find({"probe", only}),
                 "only for kind \"force\" or \"moment\"");
    for (const ProbeSpec& other : probes)
      if (other.name == s.name)
        r.fail({"probe", "name"}, *r.find({"probe", "name"}),
               "probe name \"" + s.name + "\" is also used at line " + std::to_string(other.line));
    if (s.name.find_first_of(",\"\n") != std::string::npos)
      r.fail({"probe", "name"}, *r.find({"probe", "name"}), "no commas or quotes in a probe name");
    probes.push_back(std::move(s));
  }
  return probes;
}

// ---- [[motion]]: prescribed motion of solids (cases/README.md "Moving solids") -------

constexpr double kDegree = 3.14159265358979323846 / 180;

// A reader over one [[NAME]] table: its errors name its lines and keys as a section's do.
casefile::Document one_table(const casefile::Document& doc, const char* name,
                             const casefile::Section& item) {
  casefile::Document one;
  one.path = doc.path;
  one.sections[name] = item;
  return one;
}

void check_table_keys(const CaseReader& r, const casefile::Section& item, const char* name,
                      const std::vector<std::string_view>& keys) {
  for (const auto& [key, value] : item.values)
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      r.fail(
          {name, key.c_str()},
          value, std::string("unknown key of a [[") + name + "]] (keys: " + [&] {
            std::string all;
            for (const std::string_view k : keys) all += (all.empty() ? "" : ", ") + std::string(k);
            return all;
          }() + ")");
}

int body_of(const CaseReader& r, Key key, const std::vector<std::string>& names,
            const std::string& solid) {
  for (std::size_t b = 0; b < names.size(); ++b)
    if (names[b] == solid) return static_cast<int>(b);
  std::string known;
  for (const std::string& n : names) known += (known.empty() ? "\"" : ", \"") + n + "\"";
  r.fail(key, *r.find(key), "no solid \"" + solid + "\" (solids: " + known + ")");
}

// The sine's frequency from `frequency` [Hz] or `period` [s], exactly one of them.
double read_frequency(const CaseReader& r) {
  const Key f{"motion", "frequency"}, t{"motion", "period"};
  if (r.find(f) && r.find(t)) r.fail(t, *r.find(t), "give frequency or period, not both");
  if (r.find(f)) return r.number(f, kPositive);
  if (r.find(t)) return 1 / r.number(t, kPositive);
  r.fail_missing(f);
}

// time, x[, y[, z]][, angle]: 2 columns (x only), dim + 1, or dim + 2 with the angle.
void read_motion_table(const CaseReader& r, const std::string& case_path, int dim, MotionSpec& m) {
  const Key key{"motion", "file"};
  const std::string name = r.string(key);
  const std::filesystem::path file = std::filesystem::path(name).is_absolute()
                                         ? std::filesystem::path(name)
                                         : std::filesystem::path(case_path).parent_path() / name;
  std::ifstream in(file);
  if (!in) r.fail(key, *r.find(key), "cannot open '" + file.string() + "'");
  std::string line;
  for (int row = 1; std::getline(in, line); ++row) {
    const std::string text = trim(line);
    if (text.empty() || text[0] == '#' || std::isalpha(static_cast<unsigned char>(text[0])))
      continue;  // comments and a header row
    std::vector<double> v;
    std::stringstream cells(text);
    for (std::string cell; std::getline(cells, cell, ',');) {
      char* end = nullptr;
      const std::string c = trim(cell);
      v.push_back(std::strtod(c.c_str(), &end));
      if (c.empty() || *end != '\0' || !std::isfinite(v.back()))
        r.fail(key, *r.find(key),
               file.string() + ":" + std::to_string(row) + ": not a number: '" + c + "'");
    }
    const std::size_t n = v.size();
    if (n != 2 && n != std::size_t(dim) + 1 && n != std::size_t(dim) + 2)
      r.fail(key, *r.find(key),
             file.string() + ":" + std::to_string(row) + ": expected time, x[, ...] with 2, " +
                 std::to_string(dim + 1) + " or " + std::to_string(dim + 2) + " columns (got " +
                 std::to_string(n) + ")");
    if (!m.table_time.empty() && !(v[0] > m.table_time.back()))
      r.fail(key, *r.find(key),
             file.string() + ":" + std::to_string(row) + ": times must increase");
    Vec3d d{0, 0, 0};
    const std::size_t components = n == 2 ? 1 : std::size_t(dim);
    for (std::size_t k = 0; k < components; ++k) d[k] = v[1 + k];
    m.table_time.push_back(v[0]);
    m.table_displacement.push_back(d);
    m.table_angle.push_back(n == std::size_t(dim) + 2 ? v[n - 1] * kDegree : 0.0);
  }
  if (m.table_time.size() < 2)
    r.fail(key, *r.find(key), "'" + file.string() + "' holds fewer than two rows");
}

// The rotation's axis (2D: z), as a unit vector.
Vec3d read_axis(const CaseReader& r, int dim) {
  if (dim == 2) return {0, 0, 1};
  const Key key{"motion", "axis"};
  Vec3d a = r.vector(key, 3, kAnyNumber, Vec3d{0, 0, 1});
  const double len = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  if (!(len > 0)) r.fail(key, *r.find(key), "must not be the zero vector");
  for (double& c : a) c /= len;
  return a;
}

MotionSpec read_motion(const CaseReader& r, const casefile::Section& item, const Case& c) {
  const int dim = c.physics.dim;
  check_table_keys(r, item, "motion",
                   {"solid", "kind", "amplitude", "frequency", "period", "phase",
                    "rotation_amplitude", "axis", "centre", "file", "start", "stop", "ramp"});
  MotionSpec m;
  m.line = item.line;
  const Key solid{"motion", "solid"};
  m.solid = r.string(solid, "tank");
  m.body = r.find(solid) ? body_of(r, solid, c.body_names, m.solid) : 0;
  const Key kind{"motion", "kind"};
  const std::string k = r.string(kind);
  const Vec3d zero{0, 0, 0};
  if (k == "sine") {
    m.kind = MotionSpec::Kind::kSine;
    m.amplitude = r.vector({"motion", "amplitude"}, dim, kAnyNumber, zero);
    m.frequency = read_frequency(r);
    m.phase = r.number({"motion", "phase"}, kAnyNumber, 0.0) * kDegree;
    m.rotation_amplitude = r.number({"motion", "rotation_amplitude"}, kAnyNumber, 0.0) * kDegree;
    for (const char* unused : {"file"})
      if (r.find({"motion", unused}))
        r.fail({"motion", unused}, *r.find({"motion", unused}), "only for kind = \"table\"");
  } else if (k == "table") {
    m.kind = MotionSpec::Kind::kTable;
    for (const char* unused : {"amplitude", "frequency", "period", "phase", "rotation_amplitude"})
      if (r.find({"motion", unused}))
        r.fail({"motion", unused}, *r.find({"motion", unused}), "only for kind = \"sine\"");
    read_motion_table(r, c.source_path, dim, m);
  } else {
    r.fail(kind, *r.find(kind), "must be \"sine\" or \"table\" (got \"" + k + "\")");
  }
  m.axis = read_axis(r, dim);
  m.centre = r.vector({"motion", "centre"}, dim, kAnyNumber, zero);
  m.start = r.number({"motion", "start"}, kNonNegative, 0.0);
  m.stop = r.number({"motion", "stop"}, kPositive, 1e300);
  m.ramp = r.number({"motion", "ramp"}, kNonNegative, 0.0);
  if (!(m.stop > m.start))
    r.fail({"motion", "stop"}, *r.find({"motion", "stop"}), "must be later than start");
  return m;
}

std::vector<MotionSpec> read_motions(const casefile::Document& doc, const Case& c) {
  std::vector<MotionSpec> motions;
  const auto found = doc.arrays.find("motion");
  if (found == doc.arrays.end()) return motions;
  for (const casefile::Section& item : found->second) {
    const casefile::Document one = one_table(doc, "motion", item);
    const CaseReader r(one);
    MotionSpec m = read_motion(r, item, c);
    for (const MotionSpec& other : motions)
      if (other.body == m.body)
        throw CaseError(doc.path + ":" + std::to_string(item.line) + ": [[motion]] of solid \"" +
                        m.solid + "\": it already moves by the [[motion]] at line " +
                        std::to_string(other.line));
    if (motions.size() == std::size_t(RigidSteps::kMaxBodies))
      throw CaseError(doc.path + ":" + std::to_string(item.line) + ": more than " +
                      std::to_string(RigidSteps::kMaxBodies) + " [[motion]] tables");
    motions.push_back(std::move(m));
  }
  return motions;
}

// tank.piston: the end wall at x min (its wall and dummy layers above the floor) becomes
// a solid of its own, "piston", that a [[motion]] can drive (a wave maker); it slides
// over the floor's solid layers, which stay with the tank.
void split_piston(const CaseReader& r, Case& c) {
  if (!r.boolean({"tank", "piston"}, false)) return;
  const int vertical = c.physics.dim - 1;
  const auto body = static_cast<std::int16_t>(c.body_names.size());
  c.body_names.push_back("piston");
  for (std::size_t i = 0; i < c.particles.size(); ++i) {
    const Vec3& x = c.particles.position[i];
    const double up = vertical == 1 ? x.y : x.z;
    if (c.particles.type[i] != kFluid && x.x < c.wall_face_x && up > c.floor_z)
      c.particles.body[i] = body;
  }
}

// The body ids of force and moment probes, by the names of the case's solids.
void resolve_probe_solids(const casefile::Document& doc, Case& c) {
  const auto found = doc.arrays.find("probe");
  for (ProbeSpec& s : c.run.probes) {
    if (s.kind != ProbeSpec::Kind::kForce && s.kind != ProbeSpec::Kind::kMoment) continue;
    for (const casefile::Section& item : found->second) {
      if (item.line != s.line) continue;
      const casefile::Document one = one_table(doc, "probe", item);
      const CaseReader r(one);
      const Key solid{"probe", "solid"};
      s.body = r.find(solid) ? body_of(r, solid, c.body_names, s.solid) : 0;
    }
  }
}

// Refuses a motion that carries any of its solid's particles out of the domain box
// before the end time (they would turn inactive): the corners of the solid's bounding
// box, moved rigidly, sampled finely over the run.
void check_motions_in_domain(const Case& c) {
  const PhysicsParams& p = c.physics;
  for (const MotionSpec& m : p.motions) {
    Bounds box{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
    for (std::size_t i = 0; i < c.particles.size(); ++i) {
      if (c.particles.body[i] != m.body || c.particles.type[i] == kFluid) continue;
      const Vec3& x = c.particles.position[i];
      const double xs[3] = {x.x, x.y, x.z};
      for (int k = 0; k < 3; ++k) {
        box.min[k] = std::min(box.min[k], xs[k]);
        box.max[k] = std::max(box.max[k], xs[k]);
      }
    }
    if (!(box.min[0] <= box.max[0])) continue;  // no particle of its own
    constexpr int kSamples = 20000;
    for (int s = 0; s <= kSamples; ++s) {
      const double t = c.run.end_time * s / kSamples;
      const BodyPose pose = pose_at(m, t);
      for (int corner = 0; corner < 8; ++corner) {
        const Vec3d x0{corner & 1 ? box.max[0] : box.min[0], corner & 2 ? box.max[1] : box.min[1],
                       corner & 4 ? box.max[2] : box.min[2]};
        const Vec3d x = moved_point(m, pose, x0);
        for (int k = 0; k < p.dim; ++k) {
          if (x[k] >= p.domain_min[k] && x[k] < p.domain_max[k]) continue;
          const bool low = x[k] < p.domain_min[k];
          char where[160];
          std::snprintf(where, sizeof where, "at t = %.4g s (%s %s %.4g m %s domain.%s %.4g m)", t,
                        axis_name(k), low ? "min" : "max", x[k],
                        low ? "<" : ">=", low ? "min" : "max",
                        low ? p.domain_min[k] : p.domain_max[k]);
          throw CaseError(
              c.source_path + ":" + std::to_string(m.line) + ": [[motion]] of solid \"" + m.solid +
              "\": moves its particles out of the domain " + where + "; enlarge [domain]");
        }
      }
    }
  }
}

double physical_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page_size = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page_size <= 0) return kInf;  // unknown: do not refuse
  return static_cast<double>(pages) * static_cast<double>(page_size);
}

// Exact below 1e15, else in scientific notation (absurd cases reach 1e300).
std::string format_count(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, v < 1e15 ? "%.0f" : "%.3g", v);
  return buffer;
}

// Refuses a case before generating it when its particles cannot fit.
void check_particle_budget(const CaseReader& r, double count, const ParticleBudget& budget) {
  const Key key{"particles", "spacing"};
  constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;
  const double memory = physical_memory_bytes();
  const std::string n = format_count(count) + " particles";
  const double bytes = budget.host_bytes_per_particle;
  if (count * bytes > memory) {
    char sizes[96];
    std::snprintf(sizes, sizeof sizes, " need %.3g GiB, more than this machine's %.1f GiB",
                  count / (kGiB / bytes), memory / kGiB);
    r.fail(key, *r.find(key), n + sizes);
  }
  if (count > kMaxParticleIndex) {
    r.fail(key, *r.find(key),
           n + ", more than the " + format_count(kMaxParticleIndex) + " that 32-bit indices allow");
  }
  if (count > static_cast<double>(budget.max_particles)) {
    r.fail(
        key, *r.find(key),
        n + ", more than the limit of " + format_count(static_cast<double>(budget.max_particles)));
  }
}

// Interior lattice points per axis, refusing sizes whose particles could never fit.
Index3 interior_points(const CaseReader& r, const Vec3d& interior, const PhysicsParams& p,
                       long solid_layers, const ParticleBudget& budget) {
  const Key key{"tank", "interior"};
  Index3 n{1, 1, 1};
  double box_points = 1;  // a lower bound of the solid count when n is absurd
  bool too_many = false;
  for (int k = 0; k < p.dim; ++k) {
    const double points = std::round(interior[k] / p.l0);
    if (points < 1) {
      r.fail(key, *r.find(key),
             std::string("is shorter than one spacing along ") + axis_name(k) + " (got " +
                 r.find(key)->text + ")");
    }
    too_many = too_many || points > kMaxParticleIndex;
    box_points *= points + 2.0 * static_cast<double>(solid_layers);
    if (!too_many) n[k] = static_cast<long>(points);
  }
  if (too_many) check_particle_budget(r, box_points, budget);
  return n;
}

// Fluid index range along one axis: interior lattice points within origin..origin+size.
void fluid_range(const CaseReader& r, int axis, double origin, double size, double interior,
                 double l0, long points, long& first, long& last) {
  const double eps = 1e-6 * l0;
  const Key origin_key{"fluid", "origin"};
  const Key size_key{"fluid", "size"};
  if (origin < -eps) {
    r.fail(origin_key, *r.find(origin_key),
           std::string("fluid block outside the tank interior (origin ") + axis_name(axis) + " = " +
               format_number(origin) + " < 0)");
  }
  if (origin + size > interior + 0.5 * l0 + eps) {
    r.fail(size_key, *r.find(size_key),
           std::string("fluid block outside the tank interior (origin + size = ") +
               format_number(origin + size) + " > interior + l0/2 = " +
               format_number(interior + 0.5 * l0) + " along " + axis_name(axis) + ")");
  }
  first = std::max(0L, static_cast<long>(std::ceil((origin - eps) / l0)));
  last = std::min(points - 1, static_cast<long>(std::floor((origin + size + eps) / l0)));
  if (last < first) {
    r.fail(size_key, *r.find(size_key),
           std::string("fluid block holds no lattice point along ") + axis_name(axis) + " (got " +
               r.find(size_key)->text + ")");
  }
}

// The tank and, with a [fluid] section (box_fluid), its block of water.
TankLattice read_tank(const CaseReader& r, const PhysicsParams& p, const ParticleBudget& budget,
                      bool box_fluid) {
  const int dim = p.dim;
  const int vertical = dim - 1;
  const Vec3d interior = r.vector({"tank", "interior"}, dim, kPositive);
  TankLattice t;
  t.l0 = p.l0;
  t.wall_layers = r.integer({"tank", "wall_layers"}, kAtLeastOne, 1);
  const long layers = t.wall_layers + r.integer({"tank", "dummy_layers"}, kNonNegative, 2);
  t.interior = interior_points(r, interior, p, layers, budget);

  for (int k = 0; k < dim; ++k) {
    t.solid_below[k] = layers;
    t.solid_above[k] = k == vertical ? 0 : layers;  // open top
  }
  if (!box_fluid) return t;
  const Vec3d zero{0, 0, 0};
  const Vec3d origin = r.vector({"fluid", "origin"}, dim, kAnyNumber, zero);
  const Vec3d size = r.vector({"fluid", "size"}, dim, kPositive);
  const Vec3d velocity = r.vector({"fluid", "velocity"}, dim, kAnyNumber, zero);
  for (int k = 0; k < dim; ++k) {
    fluid_range(r, k, origin[k], size[k], interior[k], p.l0, t.interior[k], t.fluid_first[k],
                t.fluid_last[k]);
  }
  if (dim == 2) t.fluid_last[2] = 0;  // the single z = 0 plane
  t.fluid_velocity = {static_cast<real>(velocity[0]), static_cast<real>(velocity[1]),
                      static_cast<real>(velocity[2])};
  return t;
}

// Default: half a spacing beyond the outer solid layer, and above the open top as much
// room again as the walls are high, for splashes.
Bounds default_domain(const TankLattice& t, int dim) {
  Bounds d;
  const long layers = t.solid_below[0];
  for (int k = 0; k < dim; ++k) {
    const double n = static_cast<double>(t.interior[k]);
    const double l = static_cast<double>(layers);
    d.min[k] = (-l - 0.5) * t.l0;
    d.max[k] = k == dim - 1 ? (2 * n + l) * t.l0 : (n + l - 0.5) * t.l0;
  }
  return d;
}

// Without a [tank]: half a spacing beyond the particles, and above them as much room
// again as they are high.
Bounds default_domain(const geometry::Aabb& particles, int dim, double l0) {
  Bounds d;
  for (int k = 0; k < dim; ++k) {
    d.min[k] = particles.min[k] - 0.5 * l0;
    d.max[k] = particles.max[k] + 0.5 * l0;
  }
  d.max[dim - 1] += particles.max[dim - 1] - particles.min[dim - 1];
  return d;
}

Bounds read_domain(const CaseReader& r, const Bounds& fallback, const Bounds& particles, int dim) {
  const Key min_key{"domain", "min"};
  const Key max_key{"domain", "max"};
  Bounds d;
  d.min = r.vector(min_key, dim, kAnyNumber, fallback.min);
  d.max = r.vector(max_key, dim, kAnyNumber, fallback.max);
  for (int k = 0; k < dim; ++k) {
    if (d.min[k] > particles.min[k]) {
      r.fail(min_key, *r.find(min_key),
             std::string("leaves particles outside the domain: ") + axis_name(k) + " min " +
                 format_number(d.min[k]) + " > lowest particle at " +
                 format_number(particles.min[k]));
    }
    if (d.max[k] < particles.max[k]) {
      r.fail(max_key, *r.find(max_key),
             std::string("leaves particles outside the domain: ") + axis_name(k) + " max " +
                 format_number(d.max[k]) + " < highest particle at " +
                 format_number(particles.max[k]));
    }
  }
  return d;
}

std::string text_with_overrides(const std::string& text,
                                const std::vector<std::string>& overrides) {
  std::string out = text;
  if (!overrides.empty() && !out.empty() && out.back() != '\n') out.push_back('\n');
  for (const std::string& setting : overrides) out += "# --set " + setting + "\n";
  return out;
}

// ---- Geometry: [tank] / [fluid] (a box tank and a box of water), [[solid]] and
// [[fluid]] tables, each a solid or fluid region of src/geometry. ----

// One [[name]] table read through a reader of its own, so that its errors name its
// lines and keys as any section's do.
struct ArrayItem {
  casefile::Document doc;
  int line = 0;
};

ArrayItem array_item(const casefile::Document& doc, const char* name,
                     const casefile::Section& item) {
  ArrayItem a;
  a.doc.path = doc.path;
  a.doc.sections[name] = item;
  a.line = item.line;
  return a;
}

void check_item_keys(const CaseReader& r, const char* array, const casefile::Section& item,
                     const std::vector<std::string_view>& known) {
  for (const auto& [key, value] : item.values)
    if (std::find(known.begin(), known.end(), key) == known.end())
      r.fail(
          {array, key.c_str()},
          value, std::string("unknown key of a [[") + array + "]] (known: " + [&] {
            std::string list;
            for (const std::string_view k : known)
              list += (list.empty() ? "" : ", ") + std::string(k);
            return list;
          }() + ")");
}

geometry::Vec3d to_geometry(const Vec3d& v) {
  return {v[0], v[1], v[2]};
}

// rotate = [axis x, y, z, degrees] in 3D, [degrees] (about z) in 2D; translate: dim numbers.
geometry::Transform read_placement(const CaseReader& r, const char* array, int dim) {
  const Key rotate_key{array, "rotate"};
  const Vec3d translate = r.vector({array, "translate"}, dim, kAnyNumber, Vec3d{0, 0, 0});
  const Value* rotate = r.find(rotate_key);
  if (rotate == nullptr)
    return geometry::Transform::axis_angle({0, 0, 1}, 0, to_geometry(translate));
  const std::size_t n = dim == 3 ? 4 : 1;
  if (rotate->kind != Value::Kind::kArray || rotate->array.size() != n)
    r.fail(rotate_key, *rotate,
           dim == 3 ? "must be [axis_x, axis_y, axis_z, degrees] (got " + rotate->text + ")"
                    : "must be [degrees] about z (got " + rotate->text + ")");
  const std::vector<double>& a = rotate->array;
  if (dim == 3 && a[0] == 0 && a[1] == 0 && a[2] == 0)
    r.fail(rotate_key, *rotate, "the rotation axis must not be zero (got " + rotate->text + ")");
  const geometry::Vec3d axis =
      dim == 3 ? geometry::Vec3d{a[0], a[1], a[2]} : geometry::Vec3d{0, 0, 1};
  return geometry::Transform::axis_angle(axis, a[n - 1], to_geometry(translate));
}

std::unique_ptr<geometry::Shape> read_shape(const CaseReader& r, const std::string& shape,
                                            const PhysicsParams& p, const std::string& case_dir) {
  const int dim = p.dim;
  const Key shape_key{"solid", "shape"};
  if (shape == "box") {
    const Vec3d origin = r.vector({"solid", "origin"}, dim, kAnyNumber);
    const Vec3d size = r.vector({"solid", "size"}, dim, kPositive);
    Vec3d hi{0, 0, 0};
    for (int k = 0; k < dim; ++k) hi[k] = origin[k] + size[k];
    return geometry::make_box(to_geometry(origin), to_geometry(hi), dim);
  }
  if (shape == "cylinder") {
    const Vec3d centre = r.vector({"solid", "center"}, dim, kAnyNumber);
    const double radius = r.number({"solid", "radius"}, kPositive);
    if (dim == 2) return geometry::make_cylinder(to_geometry(centre), {0, 0, 1}, radius, 0, 2);
    const double length = r.number({"solid", "length"}, kPositive);
    const Vec3d axis = r.vector({"solid", "axis"}, dim, kAnyNumber, Vec3d{0, 0, 1});
    if (axis[0] == 0 && axis[1] == 0 && axis[2] == 0)
      r.fail({"solid", "axis"}, *r.find({"solid", "axis"}), "the axis must not be zero");
    return geometry::make_cylinder(to_geometry(centre), to_geometry(axis), radius, length, 3);
  }
  if (shape == "sphere") {
    const Vec3d centre = r.vector({"solid", "center"}, dim, kAnyNumber);
    return geometry::make_sphere(to_geometry(centre), r.number({"solid", "radius"}, kPositive),
                                 dim);
  }
  if (shape == "stl") {
    const Key file_key{"solid", "file"};
    if (dim != 3) r.fail(shape_key, *r.find(shape_key), "an STL surface needs a 3D case");
    const std::string file = r.string(file_key);
    const double units = r.number({"solid", "units"}, kPositive, 1.0);
    const std::filesystem::path path = std::filesystem::path(file).is_absolute()
                                           ? std::filesystem::path(file)
                                           : std::filesystem::path(case_dir) / file;
    try {
      return geometry::make_mesh_shape(geometry::read_stl(path.string()), units);
    } catch (const geometry::MeshError& e) {
      r.fail(file_key, *r.find(file_key), e.what());
    }
  }
  r.fail(shape_key, *r.find(shape_key),
         "must be \"box\", \"cylinder\", \"sphere\" or \"stl\" (got \"" + shape + "\")");
}

geometry::Solid read_solid(const CaseReader& r, const casefile::Section& item,
                           const PhysicsParams& p, const std::string& case_dir) {
  check_item_keys(
      r, "solid", item,
      {"name", "shape", "kind", "thickness", "wall_layers", "dummy_layers", "open_top", "origin",
       "size", "center", "radius", "length", "axis", "file", "units", "rotate", "translate"});
  geometry::Solid s;
  s.name = r.string({"solid", "name"});
  if (s.name.find_first_of(",\"\n") != std::string::npos)
    r.fail({"solid", "name"}, *r.find({"solid", "name"}), "no commas or quotes in a solid name");
  s.l0 = p.l0;
  s.dim = p.dim;
  s.shape = read_shape(r, r.string({"solid", "shape"}), p, case_dir);
  s.place = read_placement(r, "solid", p.dim);
  const Key kind_key{"solid", "kind"};
  const std::string kind = r.string(kind_key, "filled");
  if (kind != "filled" && kind != "wall")
    r.fail(kind_key, *r.find(kind_key), "must be \"filled\" or \"wall\" (got \"" + kind + "\")");
  s.kind = kind == "wall" ? geometry::SolidKind::kWall : geometry::SolidKind::kFilled;
  s.wall_layers = r.integer({"solid", "wall_layers"}, kAtLeastOne, 1);
  s.dummy_layers = r.integer({"solid", "dummy_layers"}, kNonNegative, 2);
  const double layers = static_cast<double>(s.wall_layers + s.dummy_layers) * p.l0;
  if (s.kind == geometry::SolidKind::kFilled) {
    for (const char* key : {"thickness", "open_top"})
      if (const Value* v = r.find({"solid", key}))
        r.fail({"solid", key}, *v, "only a kind = \"wall\" solid has it");
  }
  s.thickness = r.number({"solid", "thickness"}, kPositive, layers);
  s.open_top = r.boolean({"solid", "open_top"}, false);
  s.prepare();
  return s;
}

// The tank of a [tank] section: a hollow open-top box whose inner faces lie half a
// spacing outside the outer interior points.
geometry::Solid tank_solid(const TankLattice& t, const geometry::Lattice& lattice) {
  geometry::Vec3d lo{0, 0, 0}, hi{0, 0, 0};
  for (int k = 0; k < lattice.dim; ++k) {
    lo[k] = lattice.coordinate(0) - 0.5 * t.l0;
    hi[k] = lattice.coordinate(t.interior[k] - 1) + 0.5 * t.l0;
  }
  geometry::Solid s;
  s.name = "tank";
  s.body = 0;
  s.l0 = t.l0;
  s.dim = lattice.dim;
  s.shape = geometry::make_box(lo, hi, lattice.dim);
  s.kind = geometry::SolidKind::kWall;
  s.wall_layers = t.wall_layers;
  s.dummy_layers = t.solid_below[0] - t.wall_layers;
  s.thickness = static_cast<double>(t.solid_below[0]) * t.l0;
  s.open_top = true;
  s.prepare();
  return s;
}

geometry::FluidRegion tank_fluid(const TankLattice& t, const geometry::Lattice& lattice) {
  geometry::FluidRegion f;
  for (int k = 0; k < lattice.dim; ++k) {
    f.lo[k] = lattice.coordinate(t.fluid_first[k]);
    f.hi[k] = lattice.coordinate(t.fluid_last[k]);
  }
  f.velocity = t.fluid_velocity;
  return f;
}

geometry::FluidRegion read_fluid_region(const CaseReader& r, const casefile::Section& item,
                                        const PhysicsParams& p) {
  check_item_keys(r, "fluid", item, {"shape", "origin", "size", "below", "velocity"});
  const int dim = p.dim;
  geometry::FluidRegion f;
  const Vec3d velocity = r.vector({"fluid", "velocity"}, dim, kAnyNumber, Vec3d{0, 0, 0});
  f.velocity = {static_cast<real>(velocity[0]), static_cast<real>(velocity[1]),
                static_cast<real>(velocity[2])};
  if (const Value* below = r.find({"fluid", "below"})) {
    for (const char* key : {"shape", "origin", "size"})
      if (const Value* v = r.find({"fluid", key}))
        r.fail({"fluid", key}, *v, "a region is either below = LEVEL or a shape, not both");
    f.kind = geometry::FluidRegion::Kind::kBelow;
    f.level = r.number({"fluid", "below"}, kAnyNumber);
    (void)below;
    return f;
  }
  const Key shape_key{"fluid", "shape"};
  const std::string shape = r.string(shape_key);
  if (shape != "box")
    r.fail(shape_key, *r.find(shape_key),
           "must be \"box\" (or give below = LEVEL) (got \"" + shape + "\")");
  const Vec3d origin = r.vector({"fluid", "origin"}, dim, kAnyNumber);
  const Vec3d size = r.vector({"fluid", "size"}, dim, kPositive);
  for (int k = 0; k < dim; ++k) {
    f.lo[k] = origin[k];
    f.hi[k] = origin[k] + size[k];
  }
  return f;
}

// Where a block (a fluid region or a solid) was declared: the document and key its
// errors name.
struct BlockSource {
  const casefile::Document* doc = nullptr;
  Key key{"", ""};
};

struct CaseGeometry {
  geometry::Geometry geo;
  std::vector<std::string> body_names;
  std::deque<ArrayItem> items;       // the [[fluid]] and [[solid]] tables
  std::vector<BlockSource> sources;  // per block: fluid regions, then solids
  std::optional<TankLattice> tank;   // from a [tank] section
};

const std::vector<casefile::Section>& array_of(const casefile::Document& doc, const char* name) {
  static const std::vector<casefile::Section> none;
  const auto found = doc.arrays.find(name);
  return found == doc.arrays.end() ? none : found->second;
}

[[noreturn]] void fail_block(const BlockSource& b, const std::string& reason) {
  const CaseReader r(*b.doc);
  r.fail(b.key, *r.find(b.key), reason);
}

void read_fluid_regions(const casefile::Document& doc, const PhysicsParams& p, CaseGeometry& g) {
  if (g.tank && doc.sections.count("fluid") > 0) {
    g.geo.fluids.push_back(tank_fluid(*g.tank, g.geo.lattice));
    g.sources.push_back({&doc, {"fluid", "size"}});
  }
  for (const casefile::Section& item : array_of(doc, "fluid")) {
    const ArrayItem& a = g.items.emplace_back(array_item(doc, "fluid", item));
    const CaseReader one(a.doc);
    g.geo.fluids.push_back(read_fluid_region(one, item, p));
    const bool below = g.geo.fluids.back().kind == geometry::FluidRegion::Kind::kBelow;
    g.sources.push_back({&a.doc, {"fluid", below ? "below" : "shape"}});
  }
}

// Solids in body order: the tank (0), then the others (1, 2, ...) as declared.
void read_solids(const casefile::Document& doc, const PhysicsParams& p, CaseGeometry& g) {
  std::string case_dir = std::filesystem::path(doc.path).parent_path().string();
  if (case_dir.empty()) case_dir = ".";
  std::vector<geometry::Solid> solids;
  std::vector<BlockSource> sources;
  if (g.tank) {
    solids.push_back(tank_solid(*g.tank, g.geo.lattice));
    sources.push_back({&doc, {"tank", "interior"}});
  }
  for (const casefile::Section& item : array_of(doc, "solid")) {
    const ArrayItem& a = g.items.emplace_back(array_item(doc, "solid", item));
    const CaseReader one(a.doc);
    geometry::Solid s = read_solid(one, item, p, case_dir);
    for (const geometry::Solid& other : solids)
      if (other.name == s.name)
        one.fail({"solid", "name"}, *one.find({"solid", "name"}),
                 s.name == "tank" && g.tank ? "the [tank] section is already the solid \"tank\""
                                            : "solid name \"" + s.name + "\" is used twice");
    const long at = s.name == "tank" ? 0 : static_cast<long>(solids.size());
    solids.insert(solids.begin() + at, std::move(s));
    sources.insert(sources.begin() + at, {&a.doc, {"solid", "name"}});
  }
  const bool has_tank = !solids.empty() && solids.front().name == "tank";
  if (solids.size() + (has_tank ? 0 : 1) > static_cast<std::size_t>(INT16_MAX))
    fail_block(sources.back(), "more solids than the int16 body ids allow");
  g.body_names = {"tank"};
  for (geometry::Solid& s : solids) {
    if (s.name != "tank") {
      s.body = static_cast<std::int16_t>(g.body_names.size());
      g.body_names.push_back(s.name);
    }
    g.geo.solids.push_back(std::move(s));
  }
  g.geo.tank = has_tank ? 0 : -1;
  g.sources.insert(g.sources.end(), sources.begin(), sources.end());
}

CaseGeometry read_geometry(const casefile::Document& doc, const CaseReader& r,
                           const PhysicsParams& p, const ParticleBudget& budget) {
  CaseGeometry g;
  g.geo.lattice = {p.l0, p.dim, r.number({"particles", "lattice_offset"}, kUnitClosed, 0.0)};
  const bool box_fluid = doc.sections.count("fluid") > 0;
  if (doc.sections.count("tank") > 0) {
    if (!box_fluid && array_of(doc, "fluid").empty()) r.fail_missing({"fluid", "size"});
    g.tank = read_tank(r, p, budget, box_fluid);
  } else if (box_fluid) {
    r.fail_missing({"tank", "interior"});
  }
  read_fluid_regions(doc, p, g);
  read_solids(doc, p, g);
  if (g.geo.fluids.empty())
    throw CaseError(doc.path +
                    ":1: key 'fluid': the case declares no fluid ([fluid] with [tank], "
                    "[[fluid]] tables, or [particles] file)");
  for (std::size_t k = 0; k < g.geo.fluids.size(); ++k)
    if (g.geo.fluids[k].kind == geometry::FluidRegion::Kind::kBelow &&
        (g.geo.tank < 0 || g.geo.solids[0].kind != geometry::SolidKind::kWall))
      fail_block(g.sources[k],
                 "a region below a level needs a tank (a [tank] section or a kind "
                 "= \"wall\" solid named \"tank\") to hold it");
  return g;
}

// A region or solid wholly outside a given domain is named as such (the domain's own
// check names what lies partly outside).
void check_blocks_in_domain(const CaseGeometry& g, const geometry::LatticeFill& fill,
                            const Bounds& domain) {
  for (std::size_t k = 0; k < g.sources.size(); ++k) {
    const geometry::Aabb b = fill.block_bounds(k);
    bool outside = false;
    for (int a = 0; a < g.geo.lattice.dim; ++a)
      outside = outside || b.max[a] < domain.min[a] || b.min[a] > domain.max[a];
    if (outside) fail_block(g.sources[k], "lies wholly outside the domain [domain] min..max");
  }
}

// Every region and solid must give particles: an empty one is a mistake in the file.
void check_blocks_not_empty(const CaseGeometry& g, const geometry::LatticeFill& fill) {
  for (std::size_t k = 0; k < g.sources.size(); ++k) {
    if (fill.block_counts()[k] > 0) continue;
    const bool fluid = k < g.geo.fluids.size();
    fail_block(g.sources[k],
               fluid ? "this fluid region holds no lattice point inside the tank and l0/2 clear "
                       "of every solid"
                     : "solid \"" + g.geo.solids[k - g.geo.fluids.size()].name +
                           "\" generates no particle (no lattice point within its layers)");
  }
}

Bounds to_bounds(const geometry::Aabb& b) {
  return {{b.min[0], b.min[1], b.min[2]}, {b.max[0], b.max[1], b.max[2]}};
}

// Counts the particles of the geometry (refusing what cannot fit first), checks the
// domain and, unless asked not to, generates them.
// Returns the particle count of the first fluid region.
std::size_t build_particles(const CaseReader& r, const CaseGeometry& g,
                            const ParticleBudget& budget, Particles particles, Case& c) {
  const PhysicsParams& p = c.physics;
  if (g.tank) check_particle_budget(r, count_particles(*g.tank).total(), budget);
  geometry::LatticeFill fill(g.geo);
  // Counting visits every lattice point of the blocks: refuse absurd ones on that bound.
  if (fill.points_bound() > 8.0 * kMaxParticleIndex)
    check_particle_budget(r, fill.points_bound(), budget);
  fill.count();
  check_blocks_not_empty(g, fill);
  check_particle_budget(r, static_cast<double>(fill.total()), budget);
  const Bounds at = to_bounds(fill.particle_bounds());
  Bounds fallback = default_domain(fill.particle_bounds(), p.dim, p.l0);
  if (g.tank) {  // the [tank] default, grown where other solids reach beyond it
    const Bounds tank = default_domain(*g.tank, p.dim);
    for (int k = 0; k < p.dim; ++k) {
      fallback.min[k] = std::min(tank.min[k], at.min[k] - 0.5 * p.l0);
      fallback.max[k] = std::max(tank.max[k], at.max[k] + 0.5 * p.l0);
    }
  }
  check_blocks_in_domain(g, fill,
                         {r.vector({"domain", "min"}, p.dim, kAnyNumber, fallback.min),
                          r.vector({"domain", "max"}, p.dim, kAnyNumber, fallback.max)});
  const Bounds domain = read_domain(r, fallback, at, p.dim);
  c.physics.domain_min = domain.min;
  c.physics.domain_max = domain.max;
  c.body_names = g.body_names;
  if (particles == Particles::kGenerate) c.particles = fill.generate();
  return fill.fluid_count(0);
}

// [particles] file: the particles as given, instead of any generated geometry.
void read_particles_from_file(const casefile::Document& doc, const CaseReader& r,
                              const ParticleBudget& budget, Particles particles, Case& c) {
  const Key file_key{"particles", "file"};
  for (const char* section : {"tank", "fluid"})
    if (doc.sections.count(section) > 0)
      r.fail(file_key, *r.find(file_key),
             std::string("particles from a file exclude a [") + section + "] section");
  for (const char* array : {"solid", "fluid"})
    if (!array_of(doc, array).empty())
      r.fail(file_key, *r.find(file_key),
             std::string("particles from a file exclude [[") + array + "]] tables");
  const std::string file = r.string(file_key);
  std::filesystem::path path(file);
  if (!path.is_absolute()) path = std::filesystem::path(doc.path).parent_path() / path;
  ParticleSet set;
  try {
    set = read_particle_file(path.string(), c.physics.dim);
  } catch (const ParticleFileError& e) {
    r.fail(file_key, *r.find(file_key), e.what());
  }
  check_particle_budget(r, static_cast<double>(set.size()), budget);
  geometry::Aabb at{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
  std::int16_t bodies = 0;
  for (std::size_t i = 0; i < set.size(); ++i) {
    const double x[3] = {set.position[i].x, set.position[i].y, set.position[i].z};
    for (int k = 0; k < 3; ++k) {
      at.min[k] = std::min(at.min[k], x[k]);
      at.max[k] = std::max(at.max[k], x[k]);
    }
    bodies = std::max(bodies, set.body[i]);
  }
  const Bounds domain =
      read_domain(r, default_domain(at, c.physics.dim, c.physics.l0), to_bounds(at), c.physics.dim);
  c.physics.domain_min = domain.min;
  c.physics.domain_max = domain.max;
  for (int b = 1; b <= bodies; ++b) c.body_names.push_back("body" + std::to_string(b));
  if (particles == Particles::kGenerate) c.particles = std::move(set);
}

// The dam-break diagnostics of the first fluid region's particles: its width and height
// in spacings, and the faces half a spacing behind and below it.
void set_column(std::size_t first_region_count, Case& c) {
  const int v = c.physics.dim - 1;
  const double l0 = c.physics.l0;
  if (c.particles.size() == 0 || first_region_count == 0) return;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < first_region_count; ++i) {
    const double x[3] = {c.particles.position[i].x, c.particles.position[i].y,
                         c.particles.position[i].z};
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], x[k]);
      hi[k] = std::max(hi[k], x[k]);
    }
  }
  c.column_width = std::round((hi[0] - lo[0]) / l0 + 1) * l0;
  c.column_height = std::round((hi[v] - lo[v]) / l0 + 1) * l0;
  c.wall_face_x = lo[0] - 0.5 * l0;
  c.floor_z = lo[v] - 0.5 * l0;
}

}  // namespace

Case parse_case_budgeted(const std::string& text, const std::string& path,
                         const std::vector<std::string>& overrides, const ParticleBudget& budget,
                         Particles particles) {
  casefile::Document doc = casefile::parse(text, path);
  for (const std::string& setting : overrides) apply_override(doc, setting);
  const CaseReader r(doc);
  check_known_keys(doc, r);

  Case c;
  c.source_path = path;
  c.text = text_with_overrides(text, overrides);
  c.name = r.string({"case", "name"});
  c.physics.dim = read_dim(r);
  read_physics(r, c.physics);
  read_time(r, c.physics, c.run);
  read_parallel(r, c.run);
  c.run.probes = read_probes(doc, c.physics);
  const bool hydrostatic_start = read_hydrostatic_start(r);
  const Jitter jitter = read_jitter(r);

  if (r.find({"particles", "file"}) != nullptr) {
    read_particles_from_file(doc, r, budget, particles, c);
    return c;
  }
  const CaseGeometry geometry = read_geometry(doc, r, c.physics, budget);
  const std::size_t first_region = build_particles(r, geometry, budget, particles, c);
  if (hydrostatic_start && particles == Particles::kGenerate) {
    try {
      compress_to_hydrostatic(c.particles, c.physics);
    } catch (const std::invalid_argument& e) {
      const Key key{"particles", "initial_pressure"};
      r.fail(key, *r.find(key), e.what());
    }
  }
  // After the compression, which finds its columns on the lattice.
  if (jitter.amplitude > 0 && particles == Particles::kGenerate)
    jitter_fluid(c.particles, c.physics.l0, c.physics.dim, jitter.amplitude, jitter.seed);
  const double l0 = c.physics.l0;
  if (geometry.tank && doc.sections.count("fluid") > 0) {
    const TankLattice& tank = *geometry.tank;
    const int vertical = c.physics.dim - 1;
    c.column_width = static_cast<double>(tank.fluid_last[0] - tank.fluid_first[0] + 1) * l0;
    c.column_height =
        static_cast<double>(tank.fluid_last[vertical] - tank.fluid_first[vertical] + 1) * l0;
    c.wall_face_x = geometry.geo.lattice.coordinate(0) - 0.5 * l0;
    c.floor_z = c.wall_face_x;
  } else {
    set_column(first_region, c);
  }
  split_piston(r, c);
  c.physics.motions = read_motions(doc, c);
  resolve_probe_solids(doc, c);
  if (particles == Particles::kGenerate) check_motions_in_domain(c);
  return c;
}

Case parse_case_limited(const std::string& text, const std::string& path,
                        const std::vector<std::string>& overrides, std::size_t max_particles,
                        Particles particles) {
  ParticleBudget budget;
  budget.max_particles = max_particles;
  return parse_case_budgeted(text, path, overrides, budget, particles);
}

Case parse_case(const std::string& text, const std::string& path,
                const std::vector<std::string>& overrides, Particles particles) {
  return parse_case_budgeted(text, path, overrides, {}, particles);
}

Case load_case(const std::string& path, const std::vector<std::string>& overrides,
               const ParticleBudget& budget) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaseError(path + ": cannot open case file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_case_budgeted(text.str(), path, overrides, budget, Particles::kGenerate);
}

}  // namespace mps

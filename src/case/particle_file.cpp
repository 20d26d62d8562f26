#include "case/particle_file.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "io/hdf5_handle.hpp"

namespace mps {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

ParticleSet read_hdf5(const std::string& path) {
  try {
    const auto lock = h5::lock_library();
    h5::silence_errors();
    const h5::Handle file = h5::open_file(path);
    return h5::read_particles(file.get());
  } catch (const IoError& e) {
    throw ParticleFileError(path + ": " + e.what());
  }
}

// Splits a CSV row into numbers; false when a field is not a number.
bool parse_row(const std::string& line, std::vector<double>& out) {
  out.clear();
  std::stringstream row(line);
  std::string field;
  while (std::getline(row, field, ',')) {
    std::size_t used = 0;
    try {
      out.push_back(std::stod(field, &used));
    } catch (const std::exception&) {
      return false;
    }
    if (field.find_first_not_of(" \t\r", used) != std::string::npos) return false;
  }
  return true;
}

ParticleSet read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ParticleFileError(path + ": cannot open");
  ParticleSet p;
  std::string line;
  std::vector<double> v;
  bool header_allowed = true;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    if (!parse_row(line, v)) {
      if (header_allowed) {  // a header line such as x,y,z,type,u,v,w
        header_allowed = false;
        continue;
      }
      throw ParticleFileError(where + "expected numbers x,y,z,type[,u,v,w] (got '" + line + "')");
    }
    header_allowed = false;
    if (v.size() != 4 && v.size() != 7)
      throw ParticleFileError(where +
                              "expected 4 (x,y,z,type) or 7 (x,y,z,type,u,v,w) numbers, got " +
                              std::to_string(v.size()));
    if (v[3] != 0 && v[3] != 1 && v[3] != 2)
      throw ParticleFileError(where + "type must be 0 (fluid), 1 (wall) or 2 (dummy)");
    for (const double x : v)
      if (!std::isfinite(x)) throw ParticleFileError(where + "a value is not finite");
    const Vec3 u = v.size() == 7 ? Vec3{real(v[4]), real(v[5]), real(v[6])} : Vec3{};
    p.add({real(v[0]), real(v[1]), real(v[2])}, u, static_cast<std::int8_t>(v[3]));
  }
  if (p.size() == 0) throw ParticleFileError(path + ": no particle rows");
  return p;
}

}  // namespace

ParticleSet read_particle_file(const std::string& path, int dim) {
  ParticleSet p = ends_with(path, ".h5") ? read_hdf5(path) : read_csv(path);
  std::vector<std::uint8_t> drop(p.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i) drop[i] = p.type[i] == kInactive;
  p.remove_marked(drop);
  if (p.size() == 0) throw ParticleFileError(path + ": no active particle");
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (dim == 2 && p.position[i].z != 0)
      throw ParticleFileError(path + ": particle " + std::to_string(i) +
                              " has z != 0 in a 2D case");
    p.id[i] = static_cast<std::int64_t>(i);
    p.pressure[i] = 0;
    p.number_density[i] = 0;
    p.compression[i] = 0;
  }
  return p;
}

}  // namespace mps

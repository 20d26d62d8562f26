// Host particle arrays (SoA per field, the paper's layout).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "mps/real.hpp"

namespace mps {

struct ParticleSet {
  std::vector<Vec3> position;
  std::vector<Vec3> velocity;
  std::vector<real> pressure;
  std::vector<real> number_density;
  std::vector<std::int8_t> type;
  std::vector<std::int64_t> id;  // stable across steps and re-orderings

  std::size_t size() const { return position.size(); }

  void resize(std::size_t n) {
    position.resize(n);
    velocity.resize(n);
    pressure.resize(n);
    number_density.resize(n);
    type.resize(n);
    id.resize(n);
  }

  void add(Vec3 r, Vec3 u, std::int8_t t) {
    position.push_back(r);
    velocity.push_back(u);
    pressure.push_back(0);
    number_density.push_back(0);
    type.push_back(t);
    id.push_back(static_cast<std::int64_t>(id.size()));
  }

  std::size_t count(std::int8_t t) const {
    std::size_t c = 0;
    for (auto v : type) c += (v == t);
    return c;
  }
};

}  // namespace mps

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

  // Every field re-ordered: new k = old order[k].
  template <class Index>
  void reorder(const std::vector<Index>& order) {
    permute(position, order);
    permute(velocity, order);
    permute(pressure, order);
    permute(number_density, order);
    permute(type, order);
    permute(id, order);
  }

  std::size_t count(std::int8_t t) const {
    std::size_t c = 0;
    for (auto v : type) c += (v == t);
    return c;
  }

 private:
  template <class T, class Index>
  static void permute(std::vector<T>& v, const std::vector<Index>& order) {
    std::vector<T> sorted(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = v[std::size_t(order[k])];
    v.swap(sorted);
  }
};

}  // namespace mps

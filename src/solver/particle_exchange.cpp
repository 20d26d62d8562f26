#include "solver/particle_exchange.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <type_traits>

#include "physics/pair_terms.hpp"

namespace mps {

PeerRecords take_for_peers(ParticleSet& p, ExchangeKind kind, const ExchangeBoxes& boxes) {
  PeerRecords out(std::size_t(boxes.peers));
  const auto send = [&](std::size_t i, int k) {
    std::vector<unsigned char>& to = out[std::size_t(k)];
    to.resize(to.size() + kParticleRecordBytes);
    p.pack(i, to.data() + to.size() - kParticleRecordBytes);
  };
  if (kind == ExchangeKind::kHalo) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!is_active(p.type[i])) continue;
      for (int k = 0; k < boxes.peers; ++k)
        if (boxes.halo_copy_to(p.position[i], k)) send(i, k);
    }
    return out;
  }
  std::vector<std::uint8_t> leaving(p.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!is_active(p.type[i])) continue;  // no neighbour stage reads it: it stays
    const int k = boxes.destination(p.position[i]);
    if (k < 0) continue;
    send(i, k);
    leaving[i] = 1;
  }
  p.remove_marked(leaving);
  return out;
}

void add_records(ParticleSet& p, ExchangeKind kind, const std::vector<unsigned char>& records) {
  const std::size_t count = records.size() / kParticleRecordBytes;
  p.reserve(p.size() + count);
  for (std::size_t m = 0; m < count; ++m) {
    p.append_packed(records.data() + m * kParticleRecordBytes);
    if (kind == ExchangeKind::kHalo && is_fluid(p.type.back()))
      p.type.back() = kWall, p.body.back() = kFluidCopy;
  }
}

void remove_ids(ParticleSet& p, const std::vector<std::int64_t>& sorted_ids) {
  if (sorted_ids.empty()) return;
  std::vector<std::uint8_t> drop(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    drop[i] = std::binary_search(sorted_ids.begin(), sorted_ids.end(), p.id[i]);
  p.remove_marked(drop);
}

namespace {
// The field `wanted` of a packed record, found by the field list's order and sizes.
template <class T>
T record_field(const unsigned char* record, const char* wanted, T value) {
  static const ParticleSet layout;  // the field list's types, in order
  std::size_t offset = 0;
  for_each_field(
      [&](const char* name, const auto& field) {
        static_assert(std::is_trivially_copyable_v<std::decay_t<decltype(field[0])>>);
        if (std::strcmp(name, wanted) == 0) {
          if (sizeof(field[0]) != sizeof value) throw std::logic_error("record field size");
          std::memcpy(&value, record + offset, sizeof value);
        }
        offset += sizeof(field[0]);
      },
      layout);
  return value;
}
}  // namespace

std::int64_t record_id(const unsigned char* record) {
  return record_field<std::int64_t>(record, "id", -1);
}

std::int8_t record_type(const unsigned char* record) {
  return record_field<std::int8_t>(record, "type", std::int8_t(kInactive));
}

}  // namespace mps

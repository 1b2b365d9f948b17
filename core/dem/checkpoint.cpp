#include "core/dem/checkpoint.h"

#include <type_traits>

namespace pileflow::dem {
namespace {
constexpr std::uint32_t kMagic = 0x31574650;  // "PFW1"
}

void WorldCodec::write(const World& w, ByteWriter& out) {
  out.put(kMagic);
  out.put(w.config_);  // trivially copyable: ints, doubles and the floor motion
  out.put(w.next_id_);
  out.put(w.steps_);
  out.put(w.time_origin_);
  out.put(w.rebuilds_);
  out.put(w.prepared_);
  out.put(w.rebuild_requested_);
  out.put(w.removed_);
  out.put_vector(w.pending_removal_);
  Grains::each_array(w.grains_, [&](const auto& v) { out.put_vector(v); });
  const ContactList& c = w.contacts_;
  out.put_vector(c.first);
  out.put_vector(c.second);
  out.put_vector(c.spring);
  out.put_vector(c.force);
  out.put_vector(c.normal_cross_tangential);
  out.put_vector(c.grain_offset);
  out.put_vector(c.grain_entries);
  out.put_vector(w.reference_position_);
}

World WorldCodec::read(ByteReader& in, int threads) {
  if (in.get<std::uint32_t>() != kMagic) throw std::runtime_error("not a pileflow world checkpoint");
  World w(in.get<WorldConfig>(), threads);
  w.next_id_ = in.get<std::uint64_t>();
  w.steps_ = in.get<std::uint64_t>();
  w.time_origin_ = in.get<double>();
  w.rebuilds_ = in.get<std::uint64_t>();
  w.prepared_ = in.get<bool>();
  w.rebuild_requested_ = in.get<bool>();
  w.removed_ = in.get<RemovalTally>();
  w.pending_removal_ = in.get_vector<std::uint64_t>();
  Grains& g = w.grains_;
  Grains::each_array(g, [&](auto& v) { v = in.get_vector<typename std::decay_t<decltype(v)>::value_type>(); });
  ContactList& c = w.contacts_;
  c.first = in.get_vector<std::uint32_t>();
  c.second = in.get_vector<std::uint32_t>();
  c.spring = in.get_vector<Vec3>();
  c.force = in.get_vector<Vec3>();
  c.normal_cross_tangential = in.get_vector<Vec3>();
  c.grain_offset = in.get_vector<std::uint32_t>();
  c.grain_entries = in.get_vector<std::uint32_t>();
  w.reference_position_ = in.get_vector<Vec3>();
  const std::size_t n = g.id.size();
  bool grains_consistent = true;
  Grains::each_array(g, [&](const auto& v) { grains_consistent = grains_consistent && v.size() == n; });
  const bool consistent = grains_consistent &&
                          c.second.size() == c.first.size() && c.spring.size() == c.first.size() &&
                          c.force.size() == c.first.size() &&
                          c.normal_cross_tangential.size() == c.first.size() &&
                          (c.grain_offset.empty() || c.grain_offset.size() == n + 1) &&
                          c.grain_entries.size() == 2 * c.first.size() &&
                          (w.reference_position_.empty() || w.reference_position_.size() == n);
  if (!consistent) throw std::runtime_error("checkpoint is inconsistent (array sizes differ)");
  for (std::size_t p = 0; p < c.first.size(); ++p) {
    if (c.first[p] >= n || c.second[p] >= n) throw std::runtime_error("checkpoint has a contact with an invalid grain");
  }
  return w;
}

std::string serialize_world(const World& world) {
  ByteWriter out;
  WorldCodec::write(world, out);
  return out.take();
}

World deserialize_world(std::string_view bytes, int threads) {
  ByteReader in(bytes);
  World w = WorldCodec::read(in, threads);
  if (!in.done()) throw std::runtime_error("checkpoint has trailing bytes");
  return w;
}

}  // namespace pileflow::dem

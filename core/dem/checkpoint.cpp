#include "core/dem/checkpoint.h"

#include <cmath>
#include <numbers>
#include <string>
#include <type_traits>

namespace pileflow::dem {
namespace {
// "PFW4": the contact list grouped by first grain (pair_begin, block_begin), with a
// touching flag per pair; per grain its owner (sector images), and the sector and the
// removal depth in the configuration. Format 3 ("PFW3") had no removal depth, format 2
// ("PFW2") neither owners nor sector; format 1 ("PFW1") kept per-pair forces and per-grain
// pair ends. All three are refused by name.
constexpr std::uint32_t kMagic = 0x34574650;
constexpr std::uint32_t kMagicFormat3 = 0x33574650;
constexpr std::uint32_t kMagicFormat2 = 0x32574650;
constexpr std::uint32_t kMagicFormat1 = 0x31574650;
}

void WorldCodec::write(const World& w, ByteWriter& out) {
  w.sync_grains();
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
  out.put_vector(c.touching);
  out.put_vector(c.pair_begin);
  out.put_vector(c.block_begin);
  out.put_vector(w.reference_position_);
}

World WorldCodec::read(ByteReader& in, int threads) {
  const auto magic = in.get<std::uint32_t>();
  if (magic == kMagicFormat1 || magic == kMagicFormat2 || magic == kMagicFormat3) {
    throw std::runtime_error("checkpoint is in world format " +
                             std::string(magic == kMagicFormat1 ? "1" : magic == kMagicFormat2 ? "2" : "3") +
                             ", written by an older pileflow; this build reads format 4 only");
  }
  if (magic != kMagic) throw std::runtime_error("not a pileflow world checkpoint");
  const auto config_read = in.get<WorldConfig>();
  const bool sector_plausible = std::isfinite(config_read.sector_angle) && config_read.sector_angle >= 0.0 &&
                                config_read.sector_angle <= std::numbers::pi && std::isfinite(config_read.post_radius) &&
                                config_read.post_radius >= 0.0 &&
                                (config_read.sector_angle == 0.0 || config_read.dimension == 3);
  if (!sector_plausible) throw std::runtime_error("checkpoint is inconsistent (world configuration)");
  World w(config_read, threads);
  w.next_id_ = in.get<std::uint64_t>();
  w.steps_ = in.get<std::uint64_t>();
  w.time_origin_ = in.get<double>();
  w.rebuilds_ = in.get<std::uint64_t>();
  w.prepared_ = in.get_bool();
  w.rebuild_requested_ = in.get_bool();
  w.removed_ = in.get<RemovalTally>();
  in.get_vector_into(w.pending_removal_);
  Grains& g = w.grains_;
  Grains::each_array(g, [&](auto& v) { in.get_vector_into(v); });
  ContactList& c = w.contacts_;
  in.get_vector_into(c.first);
  in.get_vector_into(c.second);
  in.get_vector_into(c.spring);
  in.get_vector_into(c.touching);
  in.get_vector_into(c.pair_begin);
  in.get_vector_into(c.block_begin);
  in.get_vector_into(w.reference_position_);
  const std::size_t n = g.id.size();
  bool grains_consistent = true;
  Grains::each_array(g, [&](const auto& v) { grains_consistent = grains_consistent && v.size() == n; });
  const bool consistent = grains_consistent &&
                          c.second.size() == c.first.size() && c.spring.size() == c.first.size() &&
                          c.touching.size() == c.first.size() &&
                          (c.pair_begin.empty() ? c.first.empty() : c.pair_begin.size() == n + 1) &&
                          (w.reference_position_.empty() || w.reference_position_.size() == n);
  if (!consistent) throw std::runtime_error("checkpoint is inconsistent (array sizes differ)");
  const WorldConfig& config = w.config_;
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if ((config.dimension != 2 && config.dimension != 3) || !plausible(config.law) || !positive(config.dt) || !std::isfinite(config.gravity) ||
      !std::isfinite(config.skin) || !(config.skin >= 0.0) || std::isnan(config.removal_radius) ||
      !std::isfinite(w.time_origin_)) {
    throw std::runtime_error("checkpoint is inconsistent (world configuration)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (static_cast<std::uint8_t>(g.kind[i]) > static_cast<std::uint8_t>(GrainKind::floor_image) ||
        !positive(g.diameter[i]) || !std::isfinite(g.inverse_mass[i]) || !std::isfinite(g.inverse_inertia[i]) ||
        !std::isfinite(g.position[i].x) || !std::isfinite(g.position[i].y) || !std::isfinite(g.position[i].z) ||
        !std::isfinite(g.velocity[i].x) || !std::isfinite(g.velocity[i].y) || !std::isfinite(g.velocity[i].z)) {
      throw std::runtime_error("checkpoint has an invalid grain (kind, diameter, mass or a non-finite state)");
    }
  }
  // Owners: a real grain is its own; an image's is a real grain, and only a sector has images.
  for (std::size_t i = 0; i < n; ++i) {
    const bool image = is_image(g.kind[i]);
    const bool owner_ok = image ? (config.sector_angle != 0.0 && g.owner[i] < n && !is_image(g.kind[g.owner[i]]) &&
                                   g.id[g.owner[i]] == g.id[i])
                                : g.owner[i] == i;
    if (!owner_ok) throw std::runtime_error("checkpoint is inconsistent (grain owners)");
  }
  for (const std::uint8_t t : c.touching) {
    if (t > 1) throw std::runtime_error("checkpoint is inconsistent (contact flags)");
  }
  for (std::size_t p = 0; p < c.first.size(); ++p) {
    if (c.first[p] >= n || c.second[p] >= n || c.first[p] >= c.second[p]) {
      throw std::runtime_error("checkpoint has a contact with an invalid grain");
    }
  }
  // The force loop trusts these ranges: every grain's pairs are its own, and blocks cover
  // the grains in order with each pair's second grain in its block or the next.
  bool ranges_consistent = c.pair_begin.empty() || (c.pair_begin.front() == 0 && c.pair_begin.back() == c.first.size());
  for (std::size_t i = 0; ranges_consistent && i + 1 < c.pair_begin.size(); ++i) {
    // Bounded by the pair count before the loop below reads first[] up to it: a later
    // decrease back to the right end must not let an early range run past the pairs.
    ranges_consistent = c.pair_begin[i] <= c.pair_begin[i + 1] && c.pair_begin[i + 1] <= c.first.size();
    for (std::uint32_t p = c.pair_begin[i]; ranges_consistent && p < c.pair_begin[i + 1]; ++p) {
      ranges_consistent = c.first[p] == i;
    }
  }
  if (!c.block_begin.empty()) {
    ranges_consistent = ranges_consistent && c.block_begin.front() == 0 && c.block_begin.back() == n;
    std::size_t block = 0;
    for (std::size_t b = 0; ranges_consistent && b + 1 < c.block_begin.size(); ++b) {
      ranges_consistent = c.block_begin[b] <= c.block_begin[b + 1];
    }
    for (std::size_t p = 0; ranges_consistent && p < c.first.size(); ++p) {
      while (block + 1 < c.block_begin.size() && c.block_begin[block + 1] <= c.first[p]) ++block;
      ranges_consistent = block + 2 < c.block_begin.size() ? c.second[p] < c.block_begin[block + 2] : true;
    }
  } else {
    ranges_consistent = ranges_consistent && c.first.empty();
  }
  if (!ranges_consistent) throw std::runtime_error("checkpoint is inconsistent (contact ranges)");
  w.list_images();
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

#pragma once
// Grain state as structure of arrays (hot state) with the bookkeeping (ids, kinds) beside it.
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

#include "core/dem/huge_pages.h"
#include "core/dem/vec3.h"

namespace pileflow::dem {

// Bit 0: follows the floor motion; bit 1: an image in a periodic sector (core/dem/sector.h),
// placed from its owner every step. Two grains whose kinds share a bit never pair: floor
// grains do not touch each other, and images meet only real grains.
enum class GrainKind : std::uint8_t { free = 0, floor = 1, image = 2, floor_image = 3 };
constexpr bool follows_floor(GrainKind k) { return (static_cast<std::uint8_t>(k) & 1U) != 0; }
constexpr bool is_image(GrainKind k) { return (static_cast<std::uint8_t>(k) & 2U) != 0; }
constexpr bool may_pair(GrainKind a, GrainKind b) {
  return (static_cast<std::uint8_t>(a) & static_cast<std::uint8_t>(b)) == 0;
}

// Gathers each array by order: new index k holds old index order[k], `threads` in
// parallel, all arrays in one parallel region (one per array cost a fork and join each,
// several microseconds on a small pile's rebuild). Arrays on huge pages go one at a time
// instead, so that each new array can take the block the one before it left: gathered
// together, all the new arrays were made while all the old ones were alive, and the
// heap kept the old ones' blocks as free space (bench/RESULTS.md).
template <class... V>
void permute(const std::vector<std::uint32_t>& order, int threads, V&... arrays) {
  const std::size_t n = order.size();
  if constexpr (sizeof...(V) > 1) {
    if (HugePageAllocator<Vec3>::huge(n)) {
      (permute(order, threads, arrays), ...);
      return;
    }
  }
  std::tuple<V...> out{V(n)...};
  [&]<std::size_t... I>(std::index_sequence<I...>) {
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t from = order[k];
      ((std::get<I>(out)[k] = arrays[from]), ...);
    }
    (arrays.swap(std::get<I>(out)), ...);
  }(std::index_sequence_for<V...>{});
}

struct Grains {
  // Hot state, read and written by the step.
  Array<Vec3> position, velocity, spin, force, torque;
  Array<double> diameter, inverse_mass, inverse_inertia;
  // Bookkeeping.
  Array<std::uint64_t> id;
  Array<GrainKind> kind;
  Array<double> floor_base_z;  // resting centre height of floor grains (0 for free ones)
  // An image's owner (the real grain it is the image of, by index); a real grain's own index.
  Array<std::uint32_t> owner;

  std::size_t size() const { return id.size(); }

  void push_back(std::uint64_t grain_id, GrainKind grain_kind, const Vec3& x, const Vec3& v,
                 const Vec3& w, double d, double inv_mass, double inv_inertia) {
    position.push_back(x);
    velocity.push_back(v);
    spin.push_back(w);
    force.push_back({});
    torque.push_back({});
    diameter.push_back(d);
    inverse_mass.push_back(inv_mass);
    inverse_inertia.push_back(inv_inertia);
    id.push_back(grain_id);
    kind.push_back(grain_kind);
    floor_base_z.push_back(follows_floor(grain_kind) ? x.z : 0.0);
    owner.push_back(static_cast<std::uint32_t>(owner.size()));
  }

  // Calls visit(array) on every per-grain array, in one fixed order: the one list that
  // reordering and the checkpoint codec share, so none of them can miss an array. The state
  // the step moves comes first (a 2D world steps on a copy of it, World::PlanarGrains), then
  // the grains' properties and bookkeeping.
  template <class Self, class Visit>
  static void each_array(Self& g, Visit&& visit) {
    each_state_array(g, visit);
    each_property_array(g, visit);
  }
  template <class Self, class Visit>
  static void each_state_array(Self& g, Visit&& visit) {
    with_state_arrays(g, [&](auto&... v) { (visit(v), ...); });
  }
  template <class Self, class Visit>
  static void each_property_array(Self& g, Visit&& visit) {
    with_property_arrays(g, [&](auto&... v) { (visit(v), ...); });
  }
  // The same arrays, in the same order, given to f at once.
  template <class Self, class F>
  static void with_state_arrays(Self& g, F&& f) {
    f(g.position, g.velocity, g.spin, g.force, g.torque);
  }
  template <class Self, class F>
  static void with_property_arrays(Self& g, F&& f) {
    f(g.diameter, g.inverse_mass, g.inverse_inertia, g.id, g.kind, g.floor_base_z, g.owner);
  }

  // Reorders every array: new index k holds old index order[k]. order may be shorter than
  // size() (the grains it omits are removed). `threads` gather in parallel (a copy each:
  // the result does not depend on it).
  void reorder(const std::vector<std::uint32_t>& order, int threads = 1) {
    with_state_arrays(*this, [&](auto&... state) {
      with_property_arrays(*this, [&](auto&... properties) { permute(order, threads, state..., properties...); });
    });
  }
  // The same for the properties only; the state arrays only take the new size, their
  // contents left for the caller to write (a 2D world's plane copy holds the state then).
  void reorder_properties(const std::vector<std::uint32_t>& order, int threads = 1) {
    with_property_arrays(*this, [&](auto&... v) { permute(order, threads, v...); });
    each_state_array(*this, [&](auto& v) { v.resize(order.size()); });
  }
};

}  // namespace pileflow::dem

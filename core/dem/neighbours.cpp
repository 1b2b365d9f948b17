// Neighbour search: a cell grid with Verlet skin lists, rebuilt when grains may have moved
// into contact range. Each rebuild also removes grains that left the disk, re-sorts the
// grains by cell for memory locality, and carries every contact's tangential history over
// (by the grains' indices before and after; in a sector by grain id), so that it survives
// rebuilds, re-sorting and removals (SPEC §3). In a periodic
// sector it also brings grains that left the wedge back through the other face and makes
// the images anew (core/dem/sector.h).
#include <algorithm>
#include <array>
#include <bit>
#include <limits>
#include <cmath>
#include <omp.h>
#include <stdexcept>
#include <string>

#include "core/dem/blowup.h"
#include "core/dem/lanes.h"
#include "core/dem/world.h"

namespace pileflow::dem {
namespace {

// A touching pair's spring, by grain id (a sector: see below).
struct HistoryEntry {
  std::uint64_t low, high;  // grain ids, low < high
  Vec3 spring;              // oriented as (low - high)
};

// A touching pair's spring, by the grains' indices before the rebuild (no sector).
struct CarriedSpring {
  std::uint32_t first, second;
  Vec3 spring;  // oriented as (first - second)
};

constexpr std::uint32_t kRemoved = ~std::uint32_t{0};

// For each set of lanes of a vector (bit l: lane l), the lanes in it in increasing order,
// then zeros: how the pair search packs the close candidates of one vector to the front.
constexpr std::size_t kWidth = Lanes::size();
constexpr auto kPackedLanes = [] {
  std::array<std::array<std::uint32_t, kWidth>, std::size_t{1} << kWidth> table{};
  for (std::size_t bits = 0; bits < table.size(); ++bits) {
    std::size_t k = 0;
    for (std::uint32_t l = 0; l < kWidth; ++l) {
      if ((bits >> l) & 1U) table[bits][k++] = l;
    }
  }
  return table;
}();

// A position in the grid's coordinates (a plane copy's has y = 0).
inline Vec3 spatial(const Vec3& x) { return x; }
inline Vec3 spatial(const Vec2& x) { return {x.x, 0.0, x.z}; }

}  // namespace

void World::rebuild_neighbours() {
  if (plane_current_) rebuild_neighbours_in<true>();
  else rebuild_neighbours_in<false>();
}

template <bool InPlane>
void World::rebuild_neighbours_in() {
  ++rebuilds_;
  rebuild_requested_ = false;
  // The positions the grid is made from (the plane copy's, or the grains' own).
  const auto positions = [&] { return hot<InPlane ? 2 : 3>(plane_.position, grains_.position); };

  const bool sector = !InPlane && config_.sector_angle != 0.0;  // sectors are 3D
  const SectorRotation turn = rotation(), turn_back = turn.inverse();
  // Sector: which free grains left the wedge (+1: through face 0, they come back rotated
  // by +angle; -1: through the other face, rotated back), by grain id.
  std::vector<std::int8_t> wrap_of_id;
  if (sector) {
    wrap_of_id.assign(next_id_, 0);
    for (std::size_t i = 0; i < grains_.size(); ++i) {
      if (grains_.kind[i] != GrainKind::free) continue;
      const Vec3& x = grains_.position[i];
      const double phi = std::atan2(x.y, x.x);
      if (phi < 0.0) wrap_of_id[grains_.id[i]] = 1;
      else if (phi >= config_.sector_angle) wrap_of_id[grains_.id[i]] = -1;
    }
  }

  // The touching pairs' springs, before indices change. Without a sector, by the grains'
  // old indices: each is found again in the new list through the grains' new indices.
  // They are written in segments, one per thread of the pass below, each in list order
  // and followed by one spare entry (see there); segment s is [carried_begin[s],
  // carried_begin[s + 1] - 1).
  UnfilledArray<CarriedSpring> carried;
  std::vector<std::size_t> carried_begin;
  // In a sector, by grain id, since the images are made anew: grouped by their low id
  // (counting sort; within a group in list order), the ones whose low id is a are
  // [history_begin[a], history_begin[a + 1]), a few at most. An image has its owner's id;
  // each spring is kept in the frame of its low-id grain's real position (turned back
  // when that grain was the image in the pair), and turned with that grain when it comes
  // back through a face.
  std::vector<std::uint32_t> history_begin;
  std::vector<HistoryEntry> history;
  if (sector) {
    history_begin.assign(next_id_ + 2, 0);
    for (std::size_t p = 0; p < contacts_.size(); ++p) {
      if (!contacts_.touching[p]) continue;
      const std::uint64_t a = grains_.id[contacts_.first[p]], b = grains_.id[contacts_.second[p]];
      ++history_begin[std::min(a, b) + 2];
    }
    for (std::size_t k = 0; k + 2 < history_begin.size(); ++k) history_begin[k + 2] += history_begin[k + 1];
    history.resize(history_begin.back());
    for (std::size_t p = 0; p < contacts_.size(); ++p) {
      if (!contacts_.touching[p]) continue;
      const std::uint32_t i = contacts_.first[p], j = contacts_.second[p];
      const std::uint64_t a = grains_.id[i], b = grains_.id[j];
      Vec3 u = a < b ? contacts_.spring[p] : -contacts_.spring[p];
      if (is_image(grains_.kind[a < b ? i : j])) u = turn_back(u);
      const std::int8_t wrap = wrap_of_id[std::min(a, b)];
      if (wrap > 0) u = turn(u);
      else if (wrap < 0) u = turn_back(u);
      history[history_begin[std::min(a, b) + 1]++] = HistoryEntry{std::min(a, b), std::max(a, b), u};
    }
  }

  // Removal: grains below the floor top beyond the disk edge, grains under the floor
  // (removal_depth), and requested ones. Each thread of the pass marks its share of the
  // grains (the force stage's share, which its cache holds), lists the ones it removes,
  // and (without a sector, where the grains do not move before the grid) takes the extent
  // of the ones it keeps; the lists and extents are then joined in grain order.
  std::sort(pending_removal_.begin(), pending_removal_.end());
  const std::size_t n_all = grains_.size();
  std::vector<std::uint8_t> keep(n_all, 1);
  const double r2_limit = config_.removal_radius * config_.removal_radius;
  struct Extent {
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    double max_d = 0.0;
    std::size_t kept = 0;
    void take(const Vec3& x) {
      ++kept;
      lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
      hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
    }
    void take(const Extent& e) {
      max_d = std::max(max_d, e.max_d);
      kept += e.kept;
      lo = {std::min(lo.x, e.lo.x), std::min(lo.y, e.lo.y), std::min(lo.z, e.lo.z)};
      hi = {std::max(hi.x, e.hi.x), std::max(hi.y, e.hi.y), std::max(hi.z, e.hi.z)};
    }
  };
  const int pass_team = parallel(std::max(n_all, contacts_.size())) ? threads_ : 1;
  std::vector<std::vector<std::uint32_t>> removed_by(pass_team);
  std::vector<Extent> extent_by(pass_team);
  if (!sector) carried_begin.assign(pass_team + 1, 0);
#pragma omp parallel num_threads(pass_team) if (pass_team > 1)
  {
    const int t = omp_get_thread_num();
    if (!sector) {
      const auto [p0, p1] = even_share(contacts_.size(), t, pass_team);
      std::size_t touching = 0;
      for (std::size_t p = p0; p < p1; ++p) touching += contacts_.touching[p];
      carried_begin[t + 1] = touching + 1;
#pragma omp barrier
      // On the first thread, so that the block comes from the process's main heap, as the
      // other large arrays do: one from another thread's heap stays there once freed, and
      // raised the peak memory by a quarter at the paper-3d scale.
#pragma omp masked
      {
        for (int u = 0; u < pass_team; ++u) carried_begin[u + 1] += carried_begin[u];
        carried.resize(carried_begin.back());
      }
#pragma omp barrier
      // Every pair is written and only a touching one advances the count (no branch per
      // pair: about a third touch, which a branch mispredicts); a write past the segment's
      // last touching pair lands in its spare entry.
      std::size_t k = carried_begin[t];
      for (std::size_t p = p0; p < p1; ++p) {
        carried[k] = CarriedSpring{contacts_.first[p], contacts_.second[p], contacts_.spring[p]};
        k += contacts_.touching[p];
      }
    }
    const auto [g0, g1] = thread_grains(t, pass_team);
    Extent& extent = extent_by[t];
    for (std::size_t i = g0; i < g1; ++i) {
      if (is_image(grains_.kind[i])) {
        keep[i] = 0;  // made anew below
        continue;
      }
      const Vec3 x = spatial(positions()[i]);
      if (grains_.kind[i] == GrainKind::free) {
        const bool left_disk = (x.z < 0.0 && x.x * x.x + x.y * x.y > r2_limit) || x.z < -config_.removal_depth;
        const bool requested =
            std::binary_search(pending_removal_.begin(), pending_removal_.end(), grains_.id[i]);
        if (left_disk || requested) {
          keep[i] = 0;
          removed_by[t].push_back(static_cast<std::uint32_t>(i));
          continue;
        }
      }
      extent.max_d = std::max(extent.max_d, grains_.diameter[i]);
      if (!sector) extent.take(x);
    }
  }
  for (const auto& removed : removed_by) {
    for (const std::uint32_t i : removed) {
      ++removed_.count;
      removed_.volume += grain_volume(grains_.diameter[i]);
    }
  }
  pending_removal_.clear();
  // The old list is not needed past this point: free it before the new one is built, so
  // that the two are never held at once (the rebuild's peak memory).
  const std::size_t pairs_before = contacts_.size();
  contacts_ = ContactList{};

  // Cell grid over the bounding box of the kept grains. Cells are ordered with x the
  // slowest axis, so that each slab of cells along x is a contiguous range of grains.
  Extent all;
  for (const Extent& e : extent_by) all.take(e);
  const double max_d = all.max_d;
  // Free-free pairs are listed within skin of contact; pairs with a floor grain within
  // skin + the floor's excursion (the floor moves without triggering rebuilds).
  const double skin = config_.skin;
  const double floor_skin = config_.skin + config_.floor.max_excursion();
  const double reach = max_d + floor_skin;  // the longest pair distance listed

  if (sector) {
    // Grains that left the wedge come back through the other face; then each real grain
    // within reach of face 0 gets its image beyond the other face.
    for (std::size_t i = 0; i < n_all; ++i) {
      if (!keep[i] || grains_.kind[i] != GrainKind::free) continue;
      const std::int8_t wrap = wrap_of_id[grains_.id[i]];
      if (wrap == 0) continue;
      const SectorRotation& r = wrap > 0 ? turn : turn_back;
      grains_.position[i] = r(grains_.position[i]);
      grains_.velocity[i] = r(grains_.velocity[i]);
      grains_.spin[i] = r(grains_.spin[i]);
    }
    const double r_min = minimum_centre_radius(config_.sector_angle, reach);
    for (std::size_t i = 0; i < n_all; ++i) {
      if (!keep[i]) continue;
      const Vec3 x = grains_.position[i];  // a copy: push_back below may move the arrays
      // No grain may be within reach of both faces, or it would meet its own image.
      const double rho = std::hypot(x.x, x.y);
      if (rho < r_min) {
        throw BlowUp(steps_, time(), grains_.id[i],
                     "grain at r = " + std::to_string(rho) + " is within reach (" + std::to_string(reach) +
                         ") of both faces of the sector; the post must keep grains at r >= " + std::to_string(r_min));
      }
      if (distance_to_face_zero(x) >= reach) continue;
      const GrainKind image_kind = grains_.kind[i] == GrainKind::free ? GrainKind::image : GrainKind::floor_image;
      const Vec3 v = grains_.velocity[i], w = grains_.spin[i];
      grains_.push_back(grains_.id[i], image_kind, turn(x), turn(v), turn(w), grains_.diameter[i], 0.0, 0.0);
      grains_.floor_base_z.back() = grains_.floor_base_z[i];
      grains_.owner.back() = static_cast<std::uint32_t>(i);
      keep.push_back(1);
    }
    // The extent, now that grains have moved and images are made.
    for (std::size_t i = 0; i < grains_.size(); ++i) {
      if (keep[i]) all.take(grains_.position[i]);
    }
  }
  const std::size_t n_grid = grains_.size();
  const std::size_t kept = all.kept;
  const Vec3 lo = all.lo, hi = all.hi;
  const bool planar = config_.dimension == 2;
  double cell = reach;
  auto cells_along = [&](double extent) {
    return static_cast<std::int64_t>(std::floor(extent / cell)) + 1;
  };
  // A runaway grain must not make the grid huge: coarser cells stay correct.
  while (kept > 0) {
    const double cells = static_cast<double>(cells_along(hi.x - lo.x)) *
                         static_cast<double>(planar ? 1 : cells_along(hi.y - lo.y)) *
                         static_cast<double>(cells_along(hi.z - lo.z));
    if (cells <= 8.0 * static_cast<double>(kept) + 4096.0) break;
    cell *= 1.5;
  }
  const std::int64_t nx = kept ? cells_along(hi.x - lo.x) : 1;
  const std::int64_t ny = (kept && !planar) ? cells_along(hi.y - lo.y) : 1;
  const std::int64_t nz = kept ? cells_along(hi.z - lo.z) : 1;
  const double inv_cell = 1.0 / cell;
  auto cell_coord = [&](double v, double origin, std::int64_t count) {
    auto c = static_cast<std::int64_t>(std::floor((v - origin) * inv_cell));
    return std::clamp<std::int64_t>(c, 0, count - 1);
  };
  auto cell_index = [&](std::int64_t cx, std::int64_t cy, std::int64_t cz) {
    return static_cast<std::size_t>((cx * ny + cy) * nz + cz);
  };
  auto cell_of = [&](const Vec3& x) {
    return cell_index(cell_coord(x.x, lo.x, nx), planar ? 0 : cell_coord(x.y, lo.y, ny), cell_coord(x.z, lo.z, nz));
  };

  // Counting sort of the kept grains by cell: the new grain order.
  const std::size_t n_cells = static_cast<std::size_t>(nx * ny * nz);
  std::vector<std::uint32_t> cell_start(n_cells + 1, 0);
  std::vector<std::uint32_t> grain_cell(n_grid, 0);
  for (std::size_t i = 0; i < n_grid; ++i) {
    if (!keep[i]) continue;
    grain_cell[i] = static_cast<std::uint32_t>(cell_of(spatial(positions()[i])));
    ++cell_start[grain_cell[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start[c + 1] += cell_start[c];
  std::vector<std::uint32_t> order(kept);
  {
    std::vector<std::uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n_grid; ++i) {
      if (keep[i]) order[fill[grain_cell[i]]++] = static_cast<std::uint32_t>(i);
    }
  }
  // Each grain's cell, in the new order.
  UnfilledArray<std::uint32_t> cell_of_grain(kept);
  for (std::size_t k = 0; k < kept; ++k) cell_of_grain[k] = grain_cell[order[k]];
  std::vector<std::uint32_t>().swap(grain_cell);
  const int reorder_threads = parallel(n_grid) ? threads_ : 1;
  if constexpr (InPlane) {
    plane_.reorder(order, reorder_threads);
    grains_.reorder_properties(order, reorder_threads);
  } else {
    grains_.reorder(order, reorder_threads);
  }
  const std::size_t n = grains_.size();
  // Each grain's new index by its old one (kRemoved for a grain removed).
  std::vector<std::uint32_t> new_index(n_grid, kRemoved);
  for (std::size_t k = 0; k < n; ++k) new_index[order[k]] = static_cast<std::uint32_t>(k);
  if (sector) {
    // Owners by their new index.
    for (std::size_t k = 0; k < n; ++k) grains_.owner[k] = new_index[grains_.owner[k]];
  } else {
    for (std::size_t k = 0; k < n; ++k) grains_.owner[k] = static_cast<std::uint32_t>(k);
  }
  std::vector<std::uint32_t>().swap(order);
  list_images();

  // Candidate pairs, j > i, floor-floor and image-image excluded (may_pair). The
  // neighbours of grain i lie in the 3 x 3 (x 3) cells around its own; j > i leaves only
  // cells at or after i's, and the cells (kx, ky, cz - 1 .. cz + 1) are contiguous, so each
  // is one range of j, the same for every grain of a cell. A pair is listed when its
  // centres are closer than (h_i + h_j) + skin, h being half the diameter plus, for a floor
  // grain, the floor's excursion. The test runs on a vector of candidates at once, on
  // copies of the positions as separate arrays padded by a vector's width (the padding is
  // NaN, never close). Which pairs beyond contact are listed changes no value of a step,
  // only which pairs it looks at.
  constexpr std::size_t width = kWidth;
  const std::size_t padded = n + width;
  const double not_a_position = std::numeric_limits<double>::quiet_NaN();
  // One block for all of them (x, z, half reach, and y in 3D), allocated and freed once.
  std::vector<double> copies((planar ? 3 : 4) * padded, not_a_position);
  double* const sx = copies.data();
  double* const sz = sx + padded;
  double* const half_reach = sz + padded;
  double* const sy = planar ? nullptr : half_reach + padded;
  {
    const auto* x = positions();
    const double excursion = config_.floor.max_excursion();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 xi = spatial(x[i]);
      sx[i] = xi.x;
      if (!planar) sy[i] = xi.y;
      sz[i] = xi.z;
      half_reach[i] = 0.5 * grains_.diameter[i] + (follows_floor(grains_.kind[i]) ? excursion : 0.0);
    }
  }
  const GrainKind* kind = grains_.kind.data();
  // Grain i against the candidates [from, to): each one's first and second grain written at
  // position `listed` onwards, and the count advanced for the close ones; the new count.
  const auto search = [&]<bool Planar>(std::size_t i, std::uint32_t from, std::uint32_t to, bool any_partner,
                                       std::uint32_t* list_first, std::uint32_t* list_second, std::size_t listed) {
    const Lanes xi(sx[i]), zi(sz[i]), hi(half_reach[i]), skin_lanes(skin);
    const Lanes yi(Planar ? 0.0 : sy[i]);
    const GrainKind kind_i = kind[i];
    for (std::uint32_t j = from; j < to; j += width) {
      const Lanes dx = xi - Lanes(sx + j, stdx::element_aligned);
      Lanes r2 = dx * dx;
      if constexpr (!Planar) {
        const Lanes dy = yi - Lanes(sy + j, stdx::element_aligned);
        r2 += dy * dy;
      }
      const Lanes dz = zi - Lanes(sz + j, stdx::element_aligned);
      r2 += dz * dz;
      const Lanes reach_ij = (hi + Lanes(half_reach + j, stdx::element_aligned)) + skin_lanes;
      // Lane l's verdict in bit l, within the range and for kinds that pair.
      unsigned bits = lane_bits(r2 < reach_ij * reach_ij);
      if (to - j < width) bits &= (1U << (to - j)) - 1U;
      if (!any_partner) {
        for (std::uint32_t l = 0; l < width && j + l < to; ++l) {
          bits &= ~(static_cast<unsigned>(!may_pair(kind_i, kind[j + l])) << l);
        }
      }
      // The close ones packed to the front (their lanes in order), a whole vector written.
      const auto& lanes = kPackedLanes[bits];
      for (std::uint32_t l = 0; l < width; ++l) {
        list_first[listed + l] = static_cast<std::uint32_t>(i);
        list_second[listed + l] = j + lanes[l];
      }
      listed += static_cast<std::size_t>(std::popcount(bits));
    }
    return listed;
  };
  // The search, on a team: chunk c of the grains (one per thread) lists its pairs into
  // its own arrays, with each grain's first pair counted from the chunk's start; then,
  // once the chunks' sizes are known, each thread copies its chunk into the list, shifts
  // its grains' pair ranges, clears the springs and flags of its pairs, and carries the
  // springs of one segment in. Chunks are joined in grain order, so the pair order does
  // not depend on the threads.
  const int chunks = threads_;
  std::vector<UnfilledArray<std::uint32_t>> chunk_first(chunks), chunk_second(chunks);
  std::vector<std::size_t> chunk_begin(chunks + 1, 0);  // where each chunk's pairs go in the list
  ContactList next;
  // Each grain's first pair, counted from its chunk's start (pair_begin, once the chunks
  // before are counted). Apart from pair_begin, which is allocated after the springs and
  // flags as before: allocated here, the same work made one-thread 2D steps 5 % slower
  // (where the arrays lie; bench/RESULTS.md).
  UnfilledArray<std::uint32_t> first_pair(n);
  // Each chunk's arrays, sized for about the old list's share (a list changes little
  // between rebuilds) so that they seldom grow. Blocks on huge pages are allocated here,
  // on the first thread, for the heap they come from (as for `carried` above): made by
  // the thread that filled them, the second thread's blocks stayed in its own heap once
  // freed, which at the paper-3d scale held 165 MB (300 B/grain) with nothing in use after
  // 16 rebuilds (bench/RESULTS.md). At that scale the first rebuild, which has no old list,
  // makes room for 8 pairs per grain (a half list; the densest piles here list about 5),
  // which costs no memory until written, rather than growing them on their threads.
  // Smaller ones are made by the thread that fills them.
  std::size_t chunk_room = pairs_before / static_cast<std::size_t>(chunks);
  if (const std::size_t guess = 8 * n / static_cast<std::size_t>(chunks);
      pairs_before == 0 && UnfilledHugePageAllocator<std::uint32_t>::huge(guess)) {
    chunk_room = guess;
  }
  const std::size_t chunk_size = chunk_room + chunk_room / 16 + 1024;
  if (UnfilledHugePageAllocator<std::uint32_t>::huge(chunk_size)) {
    for (int c = 0; c < chunks; ++c) {
      chunk_first[c].resize(chunk_size);
      chunk_second[c].resize(chunk_size);
    }
  }
  const int segments = carried_begin.empty() ? 0 : static_cast<int>(carried_begin.size()) - 1;
  bool too_many_pairs = false;
#pragma omp parallel num_threads(threads_) if (parallel(n))
  {
#pragma omp for schedule(static, 1)
    for (int c = 0; c < chunks; ++c) {
      const auto [begin, end] = even_share(n, c, chunks);
      // Filled here and moved in at the end: the vectors of chunk_first sit side by side,
      // and a push_back to them from two threads would write one cache line for every pair.
      // Every grain examined is written and only a close one advances the count (no branch
      // per grain examined: about a third of them are listed, which a branch mispredicts),
      // so there is room for a whole range of them, rounded up to vectors, before it is searched.
      // With one thread they become the list itself.
      UnfilledArray<std::uint32_t> out_first = std::move(chunk_first[c]), out_second = std::move(chunk_second[c]);
      if (out_first.empty()) {
        out_first.resize(chunk_size);
        out_second.resize(chunk_size);
      }
      std::size_t listed = 0;
      struct Range {
        std::uint32_t from, to;
      };
      std::array<Range, 9> ranges{};
      std::size_t range_count = 0;
      std::uint32_t ranges_of_cell = ~std::uint32_t{0};
      for (std::size_t i = begin; i < end; ++i) {
        first_pair[i] = static_cast<std::uint32_t>(listed);
        if (cell_of_grain[i] != ranges_of_cell) {
          ranges_of_cell = cell_of_grain[i];
          const std::int64_t cz = ranges_of_cell % nz;
          const std::int64_t cy = (ranges_of_cell / nz) % ny;
          const std::int64_t cx = ranges_of_cell / (nz * ny);
          const std::int64_t z_lo = std::max<std::int64_t>(cz - 1, 0), z_hi = std::min(cz + 1, nz - 1);
          range_count = 0;
          for (std::int64_t kx = std::max<std::int64_t>(cx - 1, 0); kx <= std::min(cx + 1, nx - 1); ++kx) {
            for (std::int64_t ky = std::max<std::int64_t>(cy - 1, 0); ky <= std::min(cy + 1, ny - 1); ++ky) {
              const Range r{cell_start[cell_index(kx, ky, z_lo)], cell_start[cell_index(kx, ky, z_hi) + 1]};
              // Ranges wholly before this cell's grains hold no j > i.
              if (r.to > cell_start[ranges_of_cell]) ranges[range_count++] = r;
            }
          }
        }
        const GrainKind kind_i = kind[i];
        const bool any_partner = kind_i == GrainKind::free && !sector;  // pairs with every kind
        for (std::size_t k = 0; k < range_count; ++k) {
          const std::uint32_t from = std::max<std::uint32_t>(ranges[k].from, static_cast<std::uint32_t>(i + 1));
          const std::uint32_t to = ranges[k].to;
          if (from >= to) continue;
          if (listed + (to - from) + width > out_first.size()) {
            const std::size_t room = std::max<std::size_t>(2 * out_first.size(), listed + (to - from) + width + 1024);
            out_first.resize(room);
            out_second.resize(room);
          }
          std::uint32_t* list_first = out_first.data();
          std::uint32_t* list_second = out_second.data();
          listed = planar ? search.template operator()<true>(i, from, to, any_partner, list_first, list_second, listed)
                          : search.template operator()<false>(i, from, to, any_partner, list_first, list_second, listed);
        }
      }
      out_first.resize(listed);
      out_second.resize(listed);
      chunk_first[c] = std::move(out_first);
      chunk_second[c] = std::move(out_second);
      chunk_begin[c + 1] = listed;
    }
    // Allocations on the first thread, for the heap they come from (as for `carried`
    // above), in two turns: the springs and flags once the chunks are freed, so that the
    // two are never held at once (the rebuild's peak memory).
#pragma omp masked
    {
      std::vector<double>().swap(copies);
      UnfilledArray<std::uint32_t>().swap(cell_of_grain);
      for (int c = 0; c < chunks; ++c) chunk_begin[c + 1] += chunk_begin[c];
      const std::size_t pairs = chunk_begin.back();
      // The force loop marks a pair index with a bit of its own (ContactList::kTouchedBefore).
      too_many_pairs = pairs >= ContactList::kTouchedBefore;
      if (!too_many_pairs) {
        // A single chunk is the list; several are copied in below.
        if (chunks == 1) {
          next.first = std::move(chunk_first[0]);
          next.second = std::move(chunk_second[0]);
        } else {
          next.first.resize(pairs);
          next.second.resize(pairs);
        }
      }
    }
#pragma omp barrier
    if (!too_many_pairs) {
      if (chunks > 1) {
#pragma omp for schedule(static, 1)
        for (int c = 0; c < chunks; ++c) {
          const std::size_t offset = chunk_begin[c], size = chunk_begin[c + 1] - offset;
          std::copy_n(chunk_first[c].data(), size, next.first.data() + offset);
          std::copy_n(chunk_second[c].data(), size, next.second.data() + offset);
          UnfilledArray<std::uint32_t>().swap(chunk_first[c]);
          UnfilledArray<std::uint32_t>().swap(chunk_second[c]);
        }
      }
#pragma omp masked
      {
        next.spring.resize(chunk_begin.back());
        next.touching.resize(chunk_begin.back());
        next.pair_begin.resize(n + 1);
        next.pair_begin[n] = static_cast<std::uint32_t>(chunk_begin.back());
      }
#pragma omp barrier
#pragma omp for schedule(static, 1)
      for (int c = 0; c < chunks; ++c) {
        const auto [begin, end] = even_share(n, c, chunks);
        const std::size_t offset = chunk_begin[c], size = chunk_begin[c + 1] - offset;
        for (std::size_t i = begin; i < end; ++i) next.pair_begin[i] = first_pair[i] + static_cast<std::uint32_t>(offset);
        std::fill_n(next.spring.data() + offset, size, Vec3{});
        std::fill_n(next.touching.data() + offset, size, std::uint8_t{0});
      }
      // History transfer by index (no sector): each old touching pair of two kept grains is
      // in the new list (it was within contact distance one drift ago, well inside the skin),
      // in its lower new index's pairs, a few at most; the spring's sign flips with the pair's
      // order.
#pragma omp for schedule(static)
      for (int segment = 0; segment < segments; ++segment) {
        for (std::size_t c = carried_begin[segment]; c + 1 < carried_begin[segment + 1]; ++c) {
          const std::uint32_t a = new_index[carried[c].first], b = new_index[carried[c].second];
          if (a == kRemoved || b == kRemoved) continue;
          const std::uint32_t low = std::min(a, b), high = std::max(a, b);
          // Without a branch per pair looked at (where the match sits varies from pair to pair).
          std::uint32_t found = kRemoved;
          for (std::uint32_t p = next.pair_begin[low]; p < next.pair_begin[low + 1]; ++p) {
            found = next.second[p] == high ? p : found;
          }
          if (found == kRemoved) continue;
          next.spring[found] = a < b ? carried[c].spring : -carried[c].spring;
          next.touching[found] = 1;
        }
      }
    }
  }
  const std::size_t pairs = chunk_begin.back();
  if (too_many_pairs) {
    throw std::length_error(std::to_string(pairs) + " candidate pairs: at most 2^31 - 1 are supported");
  }
  UnfilledArray<CarriedSpring>().swap(carried);
  UnfilledArray<std::uint32_t>().swap(first_pair);
  std::vector<std::uint32_t>().swap(new_index);

  // The blocks: one slab of cells along x each.
  next.block_begin.resize(static_cast<std::size_t>(nx) + 1);
  for (std::int64_t kx = 0; kx < nx; ++kx) next.block_begin[static_cast<std::size_t>(kx)] = cell_start[cell_index(kx, 0, 0)];
  next.block_begin.back() = static_cast<std::uint32_t>(n);

  // History transfer by id (a sector; each new pair on its own).
  if (!history.empty()) {
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(pairs))
    for (std::size_t p = 0; p < pairs; ++p) {
      const std::uint64_t a = grains_.id[next.first[p]], b = grains_.id[next.second[p]];
      const std::uint64_t low = std::min(a, b), high = std::max(a, b);
      for (std::uint32_t k = history_begin[low]; k < history_begin[low + 1]; ++k) {
        if (history[k].high == high) {
          Vec3 u = history[k].spring;
          // Into the frame of the pair as listed: turned if the low-id grain is an image here.
          if (sector && is_image(grains_.kind[a < b ? next.first[p] : next.second[p]])) u = turn(u);
          next.spring[p] = a < b ? u : -u;
          next.touching[p] = 1;
          break;
        }
      }
    }
  }
  std::vector<HistoryEntry>().swap(history);
  std::vector<std::uint32_t>().swap(history_begin);
  contacts_ = std::move(next);
  if constexpr (InPlane) plane_.reference = plane_.position;
  else reference_position_ = grains_.position;
}

}  // namespace pileflow::dem

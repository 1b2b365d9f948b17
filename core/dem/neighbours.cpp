// Neighbour search: a cell grid with Verlet skin lists, rebuilt when grains may have moved
// into contact range. Each rebuild also removes grains that left the disk, re-sorts the
// grains by cell for memory locality, and carries every contact's tangential history over
// by grain id (so it survives rebuilds, re-sorting and removals; SPEC §3).
#include <algorithm>
#include <cmath>
#include <omp.h>

#include "core/dem/world.h"

namespace pileflow::dem {
namespace {

struct HistoryEntry {
  std::uint64_t low, high;  // grain ids, low < high
  Vec3 spring;              // oriented as (low - high)
};


}  // namespace

void World::rebuild_neighbours() {
  ++rebuilds_;
  rebuild_requested_ = false;

  // Contact histories in id form, before indices change, grouped by their low id
  // (counting sort; within a group in list order): the ones whose low id is a are
  // [history_begin[a], history_begin[a + 1]), a few at most.
  std::vector<std::uint32_t> history_begin(next_id_ + 2, 0);
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    if (!contacts_.touching[p]) continue;
    const std::uint64_t a = grains_.id[contacts_.first[p]], b = grains_.id[contacts_.second[p]];
    ++history_begin[std::min(a, b) + 2];
  }
  for (std::size_t k = 0; k + 2 < history_begin.size(); ++k) history_begin[k + 2] += history_begin[k + 1];
  std::vector<HistoryEntry> history(history_begin.back());
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    if (!contacts_.touching[p]) continue;
    const std::uint64_t a = grains_.id[contacts_.first[p]], b = grains_.id[contacts_.second[p]];
    const Vec3& u = contacts_.spring[p];
    history[history_begin[std::min(a, b) + 1]++] = a < b ? HistoryEntry{a, b, u} : HistoryEntry{b, a, -u};
  }
  // The old list is not needed past this point: free it before the new one is built, so
  // that the two are never held at once (the rebuild's peak memory).
  contacts_ = ContactList{};

  // Removal: grains below the floor top beyond the disk edge, and requested ones.
  std::sort(pending_removal_.begin(), pending_removal_.end());
  const std::size_t n_all = grains_.size();
  std::vector<std::uint8_t> keep(n_all, 1);
  const double r2_limit = config_.removal_radius * config_.removal_radius;
  for (std::size_t i = 0; i < n_all; ++i) {
    if (grains_.kind[i] != GrainKind::free) continue;
    const Vec3& x = grains_.position[i];
    const bool left_disk = x.z < 0.0 && x.x * x.x + x.y * x.y > r2_limit;
    const bool requested =
        std::binary_search(pending_removal_.begin(), pending_removal_.end(), grains_.id[i]);
    if (left_disk || requested) {
      keep[i] = 0;
      ++removed_.count;
      removed_.volume += grain_volume(grains_.diameter[i]);
    }
  }
  pending_removal_.clear();

  // Cell grid over the bounding box of the kept grains. Cells are ordered with x the
  // slowest axis, so that each slab of cells along x is a contiguous range of grains.
  double max_d = 0.0;
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n_all; ++i) {
    if (!keep[i]) continue;
    ++kept;
    const Vec3& x = grains_.position[i];
    lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
    hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
    max_d = std::max(max_d, grains_.diameter[i]);
  }
  const bool planar = config_.dimension == 2;
  // Free-free pairs are listed within skin of contact; pairs with a floor grain within
  // skin + the floor's excursion (the floor moves without triggering rebuilds).
  const double skin = config_.skin;
  const double floor_skin = config_.skin + config_.floor.max_excursion();
  double cell = max_d + floor_skin;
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
  std::vector<std::uint32_t> grain_cell(n_all, 0);
  for (std::size_t i = 0; i < n_all; ++i) {
    if (!keep[i]) continue;
    grain_cell[i] = static_cast<std::uint32_t>(cell_of(grains_.position[i]));
    ++cell_start[grain_cell[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start[c + 1] += cell_start[c];
  std::vector<std::uint32_t> order(kept);
  {
    std::vector<std::uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n_all; ++i) {
      if (keep[i]) order[fill[grain_cell[i]]++] = static_cast<std::uint32_t>(i);
    }
  }
  std::vector<std::uint32_t>().swap(grain_cell);
  grains_.reorder(order, parallel(n_all) ? threads_ : 1);
  std::vector<std::uint32_t>().swap(order);
  const std::size_t n = grains_.size();

  // Candidate pairs, j > i, floor-floor excluded. The neighbours of grain i lie in the
  // 3 x 3 (x 3) cells around its own; j > i leaves only cells at or after i's, and
  // the cells (kx, ky, cz - 1 .. cz + 1) are contiguous, so each is one range of j.
  const Vec3* x = grains_.position.data();
  const double* d = grains_.diameter.data();
  const GrainKind* kind = grains_.kind.data();
  const int chunks = threads_;
  std::vector<std::vector<std::uint32_t>> chunk_first(chunks), chunk_second(chunks);
#pragma omp parallel for schedule(static, 1) num_threads(threads_) if (parallel(n))
  for (int c = 0; c < chunks; ++c) {
    const std::size_t begin = n * static_cast<std::size_t>(c) / static_cast<std::size_t>(chunks);
    const std::size_t end = n * static_cast<std::size_t>(c + 1) / static_cast<std::size_t>(chunks);
    auto& out_first = chunk_first[c];
    auto& out_second = chunk_second[c];
    for (std::size_t i = begin; i < end; ++i) {
      const std::int64_t cx = cell_coord(x[i].x, lo.x, nx);
      const std::int64_t cy = planar ? 0 : cell_coord(x[i].y, lo.y, ny);
      const std::int64_t cz = cell_coord(x[i].z, lo.z, nz);
      const std::int64_t z_lo = std::max<std::int64_t>(cz - 1, 0), z_hi = std::min(cz + 1, nz - 1);
      const bool floor_i = kind[i] == GrainKind::floor;
      for (std::int64_t kx = std::max<std::int64_t>(cx - 1, 0); kx <= std::min(cx + 1, nx - 1); ++kx) {
        for (std::int64_t ky = std::max<std::int64_t>(cy - 1, 0); ky <= std::min(cy + 1, ny - 1); ++ky) {
          const std::uint32_t from = std::max<std::uint32_t>(cell_start[cell_index(kx, ky, z_lo)],
                                                             static_cast<std::uint32_t>(i + 1));
          const std::uint32_t to = cell_start[cell_index(kx, ky, z_hi) + 1];
          for (std::uint32_t j = from; j < to; ++j) {
            const bool floor_j = kind[j] == GrainKind::floor;
            if (floor_i && floor_j) continue;
            const Vec3 r = x[i] - x[j];
            const double reach = 0.5 * (d[i] + d[j]) + (floor_i || floor_j ? floor_skin : skin);
            if (dot(r, r) < reach * reach) {
              out_first.push_back(static_cast<std::uint32_t>(i));
              out_second.push_back(j);
            }
          }
        }
      }
    }
  }
  // Chunks are joined in grain order, so the pair order does not depend on the threads.
  // Each chunk is released as soon as it is appended.
  ContactList next;
  std::size_t candidate_pairs = 0;
  for (int c = 0; c < chunks; ++c) candidate_pairs += chunk_first[c].size();
  next.first.reserve(candidate_pairs);
  next.second.reserve(candidate_pairs);
  for (int c = 0; c < chunks; ++c) {
    next.first.insert(next.first.end(), chunk_first[c].begin(), chunk_first[c].end());
    next.second.insert(next.second.end(), chunk_second[c].begin(), chunk_second[c].end());
    std::vector<std::uint32_t>().swap(chunk_first[c]);
    std::vector<std::uint32_t>().swap(chunk_second[c]);
  }
  const std::size_t pairs = next.first.size();
  next.spring.assign(pairs, Vec3{});
  next.touching.assign(pairs, 0);

  // History transfer by id (each new pair on its own).
  if (!history.empty()) {
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(pairs))
    for (std::size_t p = 0; p < pairs; ++p) {
      const std::uint64_t a = grains_.id[next.first[p]], b = grains_.id[next.second[p]];
      const std::uint64_t low = std::min(a, b), high = std::max(a, b);
      for (std::uint32_t k = history_begin[low]; k < history_begin[low + 1]; ++k) {
        if (history[k].high == high) {
          next.spring[p] = a < b ? history[k].spring : -history[k].spring;
          next.touching[p] = 1;
          break;
        }
      }
    }
  }
  std::vector<HistoryEntry>().swap(history);
  std::vector<std::uint32_t>().swap(history_begin);

  // Each grain's pairs, and the blocks (one slab of cells along x each).
  next.pair_begin.assign(n + 1, 0);
  for (std::size_t p = 0; p < pairs; ++p) ++next.pair_begin[next.first[p] + 1];
  for (std::size_t i = 0; i < n; ++i) next.pair_begin[i + 1] += next.pair_begin[i];
  next.block_begin.resize(static_cast<std::size_t>(nx) + 1);
  for (std::int64_t kx = 0; kx < nx; ++kx) next.block_begin[static_cast<std::size_t>(kx)] = cell_start[cell_index(kx, 0, 0)];
  next.block_begin.back() = static_cast<std::uint32_t>(n);
  contacts_ = std::move(next);
  reference_position_ = grains_.position;
}

}  // namespace pileflow::dem

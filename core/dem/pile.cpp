#include "core/dem/pile.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace pileflow::dem {

std::size_t build_floor(World& world, double radius, double inner) {
  const double sector = world.config().sector_angle;
  const double row = std::sqrt(3.0) / 2.0;
  if (sector != 0.0 && !hexagonal_floor_repeats(sector)) {
    // Rings: sites at (j + 1/2) sector / n on even rings and j sector / n on odd ones (half
    // a site apart), so that the rotation by the sector maps every ring onto itself.
    std::size_t count = 0;
    for (long k = 0;; ++k) {
      const double r = inner + static_cast<double>(k) * row;
      if (r > radius) break;
      const long n = std::max(1L, static_cast<long>(std::ceil(sector * r)));
      const double offset = (k % 2 != 0) ? 0.0 : 0.5;
      for (long j = 0; j < n; ++j) {
        const double phi = (static_cast<double>(j) + offset) * sector / static_cast<double>(n);
        world.add_grain({r * std::cos(phi), r * std::sin(phi), -0.5}, {}, {}, 1.0, GrainKind::floor);
        ++count;
      }
    }
    return count;
  }
  std::size_t count = 0;
  const Vec3 rest{};
  if (world.config().dimension == 2) {
    const auto k_max = static_cast<long>(std::floor(radius));
    for (long k = -k_max; k <= k_max; ++k) {
      world.add_grain({static_cast<double>(k), 0.0, -0.5}, rest, rest, 1.0, GrainKind::floor);
      ++count;
    }
    return count;
  }
  const auto j_max = static_cast<long>(std::floor(radius / row));
  for (long j = -j_max; j <= j_max; ++j) {
    const double y = static_cast<double>(j) * row;
    const double shift = (j % 2 != 0) ? 0.5 : 0.0;
    const auto i_max = static_cast<long>(std::floor(radius)) + 1;
    for (long i = -i_max; i <= i_max; ++i) {
      const double x = static_cast<double>(i) + shift;
      if (x * x + y * y > radius * radius) continue;
      if (sector != 0.0) {
        const double phi = std::atan2(y, x);
        if (phi < 0.0 || phi >= sector || std::hypot(x, y) < inner) continue;
      }
      world.add_grain({x, y, -0.5}, rest, rest, 1.0, GrainKind::floor);
      ++count;
    }
  }
  return count;
}

namespace {

struct Region {
  bool planar;
  double radius, slope, flank_norm;  // flank_norm = sqrt(1 + slope^2)
  double sector = 0.0, post = 0.0;   // a wedge of this angle outside a post (3D)
  Vec3 face_inward{};                // inward normal of the face at phi = sector

  double horizontal(const Vec3& x) const { return planar ? std::fabs(x.x) : std::hypot(x.x, x.y); }
  // Signed distance from the flank (positive inside).
  double flank_distance(const Vec3& x) const {
    return (slope * (radius - horizontal(x)) - x.z) / flank_norm;
  }
  // Grains rest on the floor (z >= a) and their centres lie inside the flank: the fill
  // fraction is then that of the nominal triangle/cone, whose flanks grains straddle.
  bool contains(const Vec3& x, double a) const {
    if (sector != 0.0) {
      const double phi = std::atan2(x.y, x.x);
      if (phi < 0.0 || phi >= sector || x.y < a || dot(x, face_inward) < a || horizontal(x) < post + a) return false;
    }
    return x.z >= a && flank_distance(x) >= 0.0 && horizontal(x) <= radius;
  }
  // Moves a grain of radius a back inside.
  void project(Vec3& x, double a) const {
    if (x.z < a) x.z = a;
    const double gap = -flank_distance(x);
    if (gap > 0.0) {
      // Outward flank normal in (r, z) is (slope, 1) / flank_norm.
      x.z -= gap / flank_norm;
      const double r = horizontal(x);
      const double dr = gap * slope / flank_norm;
      if (r > 1e-12) {
        const double scale = std::max(r - dr, 0.0) / r;
        x.x *= scale;
        if (!planar) x.y *= scale;
      }
      if (x.z < a) x.z = a;
    }
    if (sector != 0.0) {
      // Off both faces by a (the faces are planes through the axis), then off the post.
      if (x.y < a) x.y = a;
      const double in = dot(x, face_inward);
      if (in < a) x += (a - in) * face_inward;
      const double r = horizontal(x);
      if (r < post + a) {
        const double phi = r > 1e-12 ? std::atan2(x.y, x.x) : 0.5 * sector;
        x.x = (post + a) * std::cos(phi);
        x.y = (post + a) * std::sin(phi);
      }
    }
  }
  double volume() const {
    const double height = slope * radius;
    if (planar) return radius * height;
    if (sector == 0.0) return std::numbers::pi * radius * radius * height / 3.0;
    // The cone's wedge less the post's part of it: sector * int_post^R slope (R - r) r dr.
    const auto part = [&](double r) { return slope * (radius * r * r / 2.0 - r * r * r / 3.0); };
    return sector * (part(radius) - part(post));
  }
};

}  // namespace

FillReport fill_pile(World& world, const FillSpec& spec, Rng& rng) {
  const bool planar = world.config().dimension == 2;
  Region region{planar, spec.radius, spec.slope, std::sqrt(1.0 + spec.slope * spec.slope)};
  if (!planar && spec.sector_angle != 0.0) {
    region.sector = spec.sector_angle;
    region.post = spec.post_radius;
    region.face_inward = {std::sin(spec.sector_angle), -std::cos(spec.sector_angle), 0.0};
  }
  const double target = spec.packing_fraction * region.volume();
  const double height = spec.slope * spec.radius;

  // Diameters until the grains fill phi_init of the region, then random centres inside.
  std::vector<double> diameter;
  std::vector<Vec3> x;
  double filled = 0.0;
  while (filled < target) {
    const double d = rng.uniform(spec.min_diameter, 1.0);
    const double a = 0.5 * d;
    Vec3 p;
    do {
      p = {rng.uniform(-spec.radius, spec.radius), planar ? 0.0 : rng.uniform(-spec.radius, spec.radius),
           rng.uniform(0.0, height)};
    } while (!region.contains(p, a));
    diameter.push_back(d);
    x.push_back(p);
    filled += world.grain_volume(d);
  }
  const std::size_t n = x.size();

  // Jacobi relaxation on a cell grid of size 1 (the largest diameter).
  const double cell = 1.0;
  const long nx = static_cast<long>(std::ceil(2.0 * spec.radius / cell)) + 1;
  const long ny = planar ? 1 : nx;
  const long nz = static_cast<long>(std::ceil(height / cell)) + 1;
  auto coord = [&](double v, double origin, long count) {
    return std::clamp<long>(static_cast<long>(std::floor((v - origin) / cell)), 0, count - 1);
  };
  std::vector<Vec3> shift(n);
  std::vector<std::uint32_t> cell_start(static_cast<std::size_t>(nx * ny * nz) + 1);
  std::vector<std::uint32_t> order(n), cell_of(n);
  std::vector<Vec3> sorted_x(n);
  std::vector<double> sorted_d(n);
  FillReport report;
  report.grains = n;
  const int threads = world.threads();
  for (int iteration = 0; iteration < spec.max_iterations; ++iteration) {
    std::fill(cell_start.begin(), cell_start.end(), 0U);
    for (std::size_t i = 0; i < n; ++i) {
      const long c = (coord(x[i].z, 0.0, nz) * ny + (planar ? 0 : coord(x[i].y, -spec.radius, ny))) * nx +
                     coord(x[i].x, -spec.radius, nx);
      cell_of[i] = static_cast<std::uint32_t>(c);
      ++cell_start[static_cast<std::size_t>(c) + 1];
    }
    for (std::size_t c = 0; c + 1 < cell_start.size(); ++c) cell_start[c + 1] += cell_start[c];
    {
      std::vector<std::uint32_t> fill(cell_start.begin(), cell_start.end() - 1);
      for (std::size_t i = 0; i < n; ++i) order[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
    }
    // The grains in cell order, so that a grain's neighbours are near it in memory; the
    // sums run over the same neighbours in the same order as through `order` itself.
#pragma omp parallel for schedule(static) num_threads(threads) if (world.parallel(n))
    for (std::size_t k = 0; k < n; ++k) {
      sorted_x[k] = x[order[k]];
      sorted_d[k] = diameter[order[k]];
    }
    double worst = 0.0;
#pragma omp parallel for schedule(static) num_threads(threads) if (world.parallel(n)) reduction(max : worst)
    for (std::size_t s = 0; s < n; ++s) {
      // Grains in cell order too, so that consecutive grains share their neighbourhood.
      const Vec3 x_i = sorted_x[s];
      const double d_i = sorted_d[s];
      Vec3 push{};
      const long cx = coord(x_i.x, -spec.radius, nx);
      const long cy = planar ? 0 : coord(x_i.y, -spec.radius, ny);
      const long cz = coord(x_i.z, 0.0, nz);
      for (long kz = std::max(cz - 1, 0L); kz <= std::min(cz + 1, nz - 1); ++kz) {
        for (long ky = std::max(cy - 1, 0L); ky <= std::min(cy + 1, ny - 1); ++ky) {
          for (long kx = std::max(cx - 1, 0L); kx <= std::min(cx + 1, nx - 1); ++kx) {
            const auto c = static_cast<std::size_t>((kz * ny + ky) * nx + kx);
            for (std::uint32_t k = cell_start[c]; k < cell_start[c + 1]; ++k) {
              if (k == s) continue;
              const Vec3 r = x_i - sorted_x[k];
              const double reach = 0.5 * (d_i + sorted_d[k]);
              const double dist2 = dot(r, r);
              if (dist2 >= reach * reach) continue;
              const double dist = std::sqrt(dist2);
              const double overlap = reach - dist;
              worst = std::max(worst, overlap);
              // Each grain of an overlapping pair moves half the overlap apart.
              const Vec3 away = dist > 1e-12 ? r * (1.0 / dist) : Vec3{1.0, 0.0, 0.0};
              push += (0.5 * overlap) * away;
            }
          }
        }
      }
      shift[order[s]] = push;
    }
    report.iterations = iteration + 1;
    report.max_overlap = worst;
    if (worst < spec.overlap_tolerance) break;
#pragma omp parallel for schedule(static) num_threads(threads) if (world.parallel(n))
    for (std::size_t i = 0; i < n; ++i) {
      x[i] += shift[i];
      region.project(x[i], 0.5 * diameter[i]);
    }
  }
  const Vec3 rest{};
  for (std::size_t i = 0; i < n; ++i) world.add_grain(x[i], rest, rest, diameter[i], GrainKind::free);
  report.packing_fraction = filled / region.volume();
  return report;
}

}  // namespace pileflow::dem

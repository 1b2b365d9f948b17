// A periodic sector (core/dem/sector.h) against the whole pile it repeats: a wedge of
// angle theta with its grains, and the full circle made of 2 pi / theta rotated copies of
// the same grains, step for step. By symmetry the copies move as one; the sector must
// follow its copy 0 (up to the rounding of the rotations, which the flow amplifies, so
// the comparison is over a few hundred steps). Then the unit properties: a grain crossing
// a face, conservation for an elastic gas, history through crossings, rebuilds and a
// restart bit for bit, the same bits on two threads, and grains too near the axis.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "core/dem/blowup.h"
#include "core/dem/checkpoint.h"
#include "core/dem/pile.h"
#include "core/dem/rng.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

constexpr double kPi = std::numbers::pi;

struct GrainState {
  Vec3 x, v, w;
};

// Rotates a grain's state by whole sector turns until its azimuth lies in [0, angle): the
// same physical grain, seen in the wedge.
GrainState into_wedge(GrainState s, double angle) {
  const double phi = std::atan2(s.x.y, s.x.x);
  const long turns = static_cast<long>(std::floor(phi / angle));
  if (turns == 0) return s;
  const SectorRotation r = SectorRotation::by(-static_cast<double>(turns) * angle);
  return {r(s.x), r(s.v), r(s.w)};
}

GrainState state_of(const World& w, std::uint64_t id) {
  const auto& g = w.grains();
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (g.id[i] == id && !is_image(g.kind[i])) return {g.position[i], g.velocity[i], g.spin[i]};
  }
  ADD_FAILURE() << "no real grain " << id;
  return {};
}

double distance(const Vec3& a, const Vec3& b) { return norm(a - b); }

// The distance between a and the nearest periodic copy of b (b itself or b turned by
// one sector either way).
double periodic_distance(const Vec3& a, const Vec3& b, double angle) {
  return std::min({distance(a, b), distance(a, SectorRotation::by(angle)(b)), distance(a, SectorRotation::by(-angle)(b))});
}

// Grains of a wedge of `angle`: a hexagonal floor layer (sites at r >= r_min) and free
// grains at random in the annulus [r_min + 1, r_out], without overlaps.
struct WedgeGrains {
  struct Grain {
    Vec3 x, v, w;
    double d;
    GrainKind kind;
  };
  std::vector<Grain> grains;
};

WedgeGrains make_wedge(double angle, double r_min, double r_out, int free_count, std::uint64_t seed) {
  WedgeGrains out;
  const double row = std::sqrt(3.0) / 2.0;
  for (long j = -static_cast<long>(r_out / row) - 1; j <= static_cast<long>(r_out / row) + 1; ++j) {
    for (long i = -static_cast<long>(r_out) - 2; i <= static_cast<long>(r_out) + 2; ++i) {
      const Vec3 x{static_cast<double>(i) + ((j % 2 != 0) ? 0.5 : 0.0), static_cast<double>(j) * row, -0.5};
      const double r = std::hypot(x.x, x.y), phi = std::atan2(x.y, x.x);
      if (r < r_min || r > r_out + 1.0 || phi < 0.0 || phi >= angle) continue;
      out.grains.push_back({x, {}, {}, 1.0, GrainKind::floor});
    }
  }
  Rng rng(seed);
  int placed = 0;
  while (placed < free_count) {
    const double d = rng.uniform(0.8, 1.0);
    const double r = rng.uniform(r_min + 1.0, r_out), phi = rng.uniform(0.0, angle), z = rng.uniform(0.5, 2.5);
    const Vec3 x{r * std::cos(phi), r * std::sin(phi), z};
    bool clear = true;
    for (const auto& g : out.grains) {
      if (g.kind == GrainKind::free && periodic_distance(g.x, x, angle) < 0.5 * (g.d + d) + 0.02) clear = false;
    }
    if (!clear) continue;
    const Vec3 v{rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)};
    const Vec3 w{rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)};
    out.grains.push_back({x, v, w, d, GrainKind::free});
    ++placed;
  }
  return out;
}

WorldConfig pile_config(double angle, double post) {
  WorldConfig cfg = testing::config(3, 1e4, 2.0 / 7.0, 0.5, 0.7, 20.0, 1.0);
  cfg.floor.amplitude = 0.08;
  cfg.floor.angular_frequency = 2 * kPi * 1.43;
  cfg.skin = 0.3 + cfg.floor.max_excursion();
  cfg.sector_angle = angle;
  cfg.post_radius = post;
  return cfg;
}

// The smallest post for this config's neighbour reach (grains of diameter at most 1, the
// smallest free radius 0.4).
double post_for(const WorldConfig& cfg) {
  return minimum_post_radius(cfg.sector_angle, 1.0 + cfg.skin + cfg.floor.max_excursion(), 0.4) + 0.05;
}

// Adds the wedge's grains to a sector world (ids 0..N-1), or `copies` rotated copies of them
// to a full world (copy k's grain m has id k N + m).
void add_wedge(World& world, const WedgeGrains& wedge, int copies, double angle) {
  for (int k = 0; k < copies; ++k) {
    const SectorRotation r = SectorRotation::by(k * angle);
    for (const auto& g : wedge.grains) world.add_grain(r(g.x), r(g.v), r(g.w), g.d, g.kind);
  }
}

class SectorAgainstFull : public ::testing::TestWithParam<int> {};

TEST_P(SectorAgainstFull, FollowsCopyZeroOfTheWholePile) {
  const int degrees = GetParam();
  const double angle = degrees * kPi / 180.0;
  const int copies = 360 / degrees;
  WorldConfig cfg = pile_config(angle, 0.0);
  cfg.post_radius = post_for(cfg);
  const double r_min = cfg.post_radius + 0.4;
  const WedgeGrains wedge = make_wedge(angle, r_min, r_min + 8.0, 60 * 90 / degrees + 40, 7);
  World sector(cfg);
  add_wedge(sector, wedge, 1, angle);
  WorldConfig full_cfg = cfg;
  full_cfg.sector_angle = 0.0;  // the same post, no periodicity
  World full(full_cfg);
  add_wedge(full, wedge, copies, angle);
  const std::size_t n = wedge.grains.size();

  // Each check compares the sector with the full pile's copy 0 (`worst`), and the full
  // pile's copy 1 with its own copy 0 (`own`): how far rounding, grown by the flow, has
  // already broken the whole pile's own symmetry by then. The sector is right when it
  // differs from the full pile by no more than that.
  std::size_t images_touching = 0;
  std::vector<std::uint8_t> crossed(n, 0);
  constexpr int kSteps = 4000;
  int compared_steps = 0;
  for (int step = 0; step < kSteps; ++step) {
    sector.step();
    full.step();
    const auto& g = sector.grains();
    const auto& c = sector.contacts();
    for (std::size_t p = 0; p < c.size(); ++p) {
      if (c.touching[p] && (is_image(g.kind[c.first[p]]) || is_image(g.kind[c.second[p]]))) ++images_touching;
    }
    if (step % 250 != 249) continue;
    double worst = 0.0, own = 0.0;
    for (std::size_t m = 0; m < n; ++m) {
      if (wedge.grains[m].kind != GrainKind::free) continue;
      const GrainState a = into_wedge(state_of(sector, m), angle), b = into_wedge(state_of(full, m), angle);
      const GrainState b1 = into_wedge(state_of(full, m + n), angle);
      worst = std::max({worst, distance(a.x, b.x), distance(a.v, b.v), distance(a.w, b.w)});
      own = std::max({own, distance(b1.x, b.x), distance(b1.v, b.v), distance(b1.w, b.w)});
      const double phi = std::atan2(state_of(full, m).x.y, state_of(full, m).x.x);
      if (phi < 0.0 || phi >= angle) crossed[m] = 1;
    }
    if (own > 1e-3) break;  // both have grown to the size of the flow itself: no longer a test
    compared_steps = step + 1;
    // Core units: d, sqrt(g d), sqrt(g/d). A wrong image force, frame or history would
    // show at once at the 1e-2 level, far above the symmetry's own rounding.
    EXPECT_LE(worst, 4.0 * own + 1e-12) << degrees << " degrees, step " << step + 1 << ": own " << own;
  }
  // The comparison means something: it ran long enough, contacts across the faces carried
  // force, and grains left the wedge (coming back through the other face in the sector).
  EXPECT_GE(compared_steps, 2000);
  EXPECT_GT(images_touching, 100U);
  EXPECT_GE(std::count(crossed.begin(), crossed.end(), 1), 1);
}

INSTANTIATE_TEST_SUITE_P(Angles, SectorAgainstFull, ::testing::Values(60, 90, 180));

TEST(Sector, GrainCrossingAFaceComesBackRotatedWithItsSpeedAndSpin) {
  const double angle = kPi / 3.0;
  WorldConfig cfg = testing::config(3, 1e4, 2.0 / 7.0, 0.5, 0.7, 20.0, 0.0);
  cfg.sector_angle = angle;
  World w(cfg);
  // Just inside face `angle`, moving out through it (+phi) and a little outwards.
  const double phi = angle - 0.01, r = 10.0;
  const Vec3 x0{r * std::cos(phi), r * std::sin(phi), 2.0};
  const Vec3 v0{-std::sin(phi) * 0.7 + 0.1 * std::cos(phi), std::cos(phi) * 0.7 + 0.1 * std::sin(phi), 0.05};
  const Vec3 w0{0.3, -0.2, 0.9};
  const auto id = w.add_grain(x0, v0, w0, 1.0, GrainKind::free);
  const double t_end = 2.0;
  w.advance_to(t_end);
  const GrainState s = state_of(w, id);
  // Free flight: x0 + v0 t in the whole space, seen in the wedge one turn back.
  const SectorRotation back = SectorRotation::by(-angle);
  const Vec3 flown = x0 + w.time() * v0;
  ASSERT_GE(std::atan2(flown.y, flown.x), angle) << "the grain must have crossed";
  EXPECT_LT(distance(s.x, back(flown)), 1e-12);
  EXPECT_LT(distance(s.v, back(v0)), 1e-15);
  EXPECT_LT(distance(s.w, back(w0)), 1e-15);
  EXPECT_NEAR(norm(s.v), norm(v0), 1e-15);
  EXPECT_NEAR(norm(s.w), norm(w0), 1e-15);
  const double phi_now = std::atan2(s.x.y, s.x.x);
  EXPECT_GE(phi_now, -0.05);
  EXPECT_LT(phi_now, 0.2) << "came back in through face 0";
}

// Angular momentum about the axis (orbital and spin) and energy of an elastic,
// frictionless gas in a 90 degree sector with no gravity or floor: both are conserved by
// the whole pile's dynamics, so the sector must conserve them too.
TEST(Sector, ElasticGasConservesEnergyAndAngularMomentumAboutTheAxis) {
  const double angle = kPi / 2.0;
  WorldConfig cfg = testing::config(3, 1e4, 2.0 / 7.0, 0.0, 1.0, 40.0, 0.0);
  cfg.sector_angle = angle;
  cfg.post_radius = 0.0;
  World w(cfg);
  Rng rng(3);
  std::vector<Vec3> placed;
  while (placed.size() < 200) {
    const double r = rng.uniform(6.0, 14.0), phi = rng.uniform(0.0, angle), z = rng.uniform(0.0, 4.0);
    const Vec3 x{r * std::cos(phi), r * std::sin(phi), z};
    bool clear = true;
    for (const auto& y : placed) clear = clear && periodic_distance(x, y, angle) > 1.02;
    if (!clear) continue;
    placed.push_back(x);
    w.add_grain(x, {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)}, {}, 1.0, GrainKind::free);
  }
  auto angular_momentum = [&] {
    double l = 0.0;
    const auto& g = w.grains();
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (g.kind[i] != GrainKind::free) continue;
      const double m = 1.0 / g.inverse_mass[i], inertia = 1.0 / g.inverse_inertia[i];
      l += m * (g.position[i].x * g.velocity[i].y - g.position[i].y * g.velocity[i].x) + inertia * g.spin[i].z;
    }
    return l;
  };
  w.prepare();
  const double e0 = w.energies().total(), l0 = angular_momentum();
  std::size_t across = 0;
  for (int step = 0; step < 3000; ++step) {
    w.step();
    const auto& g = w.grains();
    const auto& c = w.contacts();
    for (std::size_t p = 0; p < c.size(); ++p) {
      if (c.touching[p] && (is_image(g.kind[c.first[p]]) || is_image(g.kind[c.second[p]]))) ++across;
    }
  }
  EXPECT_GT(across, 50U) << "collisions across the faces";
  // Velocity Verlet with central, rotation-invariant pair forces conserves L_z to
  // rounding; the energy to O(dt^2) over a collision, here at dt = t_col / 40.
  EXPECT_NEAR(angular_momentum(), l0, 1e-10 * std::fabs(l0) + 1e-12);
  EXPECT_NEAR(w.energies().total(), e0, 2e-3 * e0);
}

// The largest difference, over the real free grains by id, of position, velocity and
// spin seen in the wedge.
double largest_difference(const World& a, const World& b, std::size_t ids) {
  const double angle = a.config().sector_angle;
  double worst = 0.0;
  for (std::uint64_t id = 0; id < ids; ++id) {
    const GrainState s = into_wedge(state_of(a, id), angle), t = into_wedge(state_of(b, id), angle);
    worst = std::max({worst, distance(s.x, t.x), distance(s.v, t.v), distance(s.w, t.w)});
  }
  return worst;
}

// A settling pile in a 60 degree sector: its history goes through crossings of both faces
// and a restart bit for bit, and gives the same bits on two threads. A rebuild forced at
// every step brings grains back through a face earlier, which moves rounding but not
// the physics: the states agree to rounding grown by the flow (with a spring left in the
// wrong frame they differ by 1 to 10 d).
TEST(Sector, HistorySurvivesCrossingsRebuildsAndRestart) {
  const WorldConfig cfg = [] {
    WorldConfig c = pile_config(kPi / 3.0, 0.0);
    c.post_radius = post_for(c);
    return c;
  }();
  const WedgeGrains wedge = make_wedge(cfg.sector_angle, cfg.post_radius + 0.4, cfg.post_radius + 8.4, 120, 5);
  auto build = [&](int threads) {
    World w(cfg, threads);
    w.set_parallel_minimum(0);
    add_wedge(w, wedge, 1, cfg.sector_angle);
    return w;
  };
  World reference = build(1);
  reference.advance_to(3.0);
  World two = build(2);
  two.advance_to(3.0);
  EXPECT_EQ(reference.state_hash(), two.state_hash());

  World first_half = build(1);
  first_half.advance_to(1.5);
  World restarted = deserialize_world(serialize_world(first_half), 2);
  restarted.set_parallel_minimum(0);
  restarted.advance_to(3.0);
  EXPECT_EQ(restarted.state_hash(), reference.state_hash());

  // Over a shorter run: the flow grows any rounding difference by about 10^4 per time
  // unit (the whole pile's own symmetry does the same, SectorAgainstFull).
  World rebuilt = build(1), unforced = build(1);
  while (rebuilt.time() < 1.0) {
    rebuilt.request_rebuild();
    rebuilt.step();
  }
  unforced.advance_to(1.0);
  EXPECT_EQ(rebuilt.steps(), unforced.steps());
  EXPECT_LT(largest_difference(rebuilt, unforced, wedge.grains.size()), 1e-8);
  EXPECT_GT(reference.neighbour_rebuilds(), 5U);
}

// The floor a sector job builds (build_floor in the wedge): repeated by the rotation, it
// leaves no hole a grain could fall through anywhere a free grain can be, across the
// seam at the faces and next to the post included. A grain of diameter d_min = 0.7 rests on
// three floor grains (diameter 1) unless some point of the floor plane is farther than
// (1 + d_min) / 2 = 0.85 from every floor centre; the hexagonal layer's worst is 0.577.
TEST(Sector, FloorHasNoHoleAGrainFallsThrough) {
  for (int degrees : {30, 45, 60, 90, 120, 180}) {
    WorldConfig cfg = pile_config(degrees * kPi / 180.0, 0.0);
    const double inner = minimum_centre_radius(cfg.sector_angle, 1.0 + cfg.skin + cfg.floor.max_excursion()) + 0.1;
    cfg.post_radius = inner + 0.5;
    World w(cfg);
    const double radius = 20.0;
    build_floor(w, radius, inner);
    std::vector<Vec3> sites;
    const auto& g = w.grains();
    for (int turn = -1; turn <= 1; ++turn) {
      const SectorRotation r = SectorRotation::by(turn * cfg.sector_angle);
      for (std::size_t i = 0; i < g.size(); ++i) sites.push_back(r(g.position[i]));
    }
    double worst = 0.0;
    for (double rho = cfg.post_radius; rho <= radius - 1.0; rho += 0.05) {
      for (double phi = -0.02; phi <= cfg.sector_angle + 0.02; phi += 0.02 / rho) {
        const Vec3 p{rho * std::cos(phi), rho * std::sin(phi), -0.5};
        double nearest = 1e9;
        for (const Vec3& q : sites) nearest = std::min(nearest, distance(p, q));
        worst = std::max(worst, nearest);
      }
    }
    EXPECT_LT(worst, 0.85) << degrees << " degrees";
    EXPECT_GT(worst, 0.5) << degrees << " degrees";
  }
}

TEST(Sector, GrainsWithinReachOfBothFacesAreRefused) {
  WorldConfig cfg = pile_config(kPi / 3.0, 0.0);
  World w(cfg);
  w.add_grain({1.0, 0.5, 2.0}, {}, {}, 1.0, GrainKind::free);
  try {
    w.step();
    FAIL() << "a grain near the axis of a sector without a post was accepted";
  } catch (const BlowUp& e) {
    EXPECT_NE(std::string(e.what()).find("both faces of the sector"), std::string::npos) << e.what();
  }
  WorldConfig planar = pile_config(kPi / 3.0, 0.0);
  planar.dimension = 2;
  EXPECT_THROW(World{planar}, std::invalid_argument);
  WorldConfig wide = pile_config(1.5 * kPi, 0.0);
  EXPECT_THROW(World{wide}, std::invalid_argument);
  // A post (on the z axis) needs a 3D world too, sector or not.
  WorldConfig planar_post = testing::config(2, 1e4, 2.0 / 7.0, 0.5, 0.7, 20.0, 0.0);
  planar_post.post_radius = 1.0;
  try {
    World refused{planar_post};
    FAIL() << "a post in a 2D world was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("post needs a 3D world"), std::string::npos) << e.what();
  }
}

TEST(Sector, PostPushesGrainsOutAlongTheRadius) {
  WorldConfig cfg = testing::config(3, 1e4, 2.0 / 7.0, 0.5, 0.7, 20.0, 0.0);
  cfg.post_radius = 2.0;
  World w(cfg);
  // Thrown at the post: it comes back out with the restitution of a fixed grain.
  const double v_in = 0.5;
  const auto id = w.add_grain({3.0 / std::sqrt(2.0), 3.0 / std::sqrt(2.0), 1.0},
                              {-v_in / std::sqrt(2.0), -v_in / std::sqrt(2.0), 0.0}, {}, 1.0, GrainKind::free);
  w.advance_to(6.0);
  const GrainState s = state_of(w, id);
  const double radial = (s.x.x * s.v.x + s.x.y * s.v.y) / std::hypot(s.x.x, s.x.y);
  EXPECT_GT(radial, 0.0);
  // Linear law against a fixed partner (reduced mass m, not m/2): e' = exp(-eta pi / (2 m omega')).
  const LinearLaw law = std::get<LinearLaw>(cfg.law);
  const double gamma = law.normal_damping / 2.0, omega = std::sqrt(law.normal_stiffness - gamma * gamma);
  EXPECT_NEAR(radial / v_in, std::exp(-gamma * kPi / omega), 2e-3);
  EXPECT_NEAR(s.w.z, 0.0, 1e-15) << "frictionless: no spin";
  EXPECT_NEAR(std::atan2(s.v.y, s.v.x), std::atan2(s.x.y, s.x.x), 1e-12) << "along the radius";
}

}  // namespace
}  // namespace pileflow::dem

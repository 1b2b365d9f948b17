// The force loop's SIMD batches of the contact law against the same law on one pair:
// every lane, any batch size (padded tails included), must give the bits of
// contact_force<S, Law>, in 2D and 3D, for sticking, sliding, just-formed and k_t = 0
// contacts, with the linear and the Hertz-Mindlin law.
// And a world checkpoint of the previous format is refused by name.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "core/dem/bytes.h"
#include "core/dem/checkpoint.h"
#include "core/dem/contact_batch.h"
#include "core/dem/rng.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Case {
  double rx, ry, rz, reach, vx, vy, vz, lx, ly, lz, ux, uy, uz;
};

// A touching pair: overlap up to 5 % of the reach, velocities and spins of order one,
// springs from zero (just formed) to past the Coulomb cap.
Case random_case(Rng& rng, bool planar) {
  Case c{};
  const double reach = rng.uniform(0.7, 1.0);
  const double dist = reach * rng.uniform(0.95, 1.0);
  double nx = rng.uniform(-1, 1), ny = planar ? 0.0 : rng.uniform(-1, 1), nz = rng.uniform(-1, 1);
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  nx /= len, ny /= len, nz /= len;
  c.rx = dist * nx, c.ry = dist * ny, c.rz = dist * nz, c.reach = reach;
  c.vx = rng.uniform(-1, 1), c.vy = planar ? 0.0 : rng.uniform(-1, 1), c.vz = rng.uniform(-1, 1);
  c.lx = planar ? 0.0 : rng.uniform(-1, 1), c.ly = rng.uniform(-1, 1), c.lz = planar ? 0.0 : rng.uniform(-1, 1);
  const double spring = rng.uniform(0.0, 1.0) < 0.2 ? 0.0 : rng.uniform(0.0, 0.02);
  c.ux = spring * rng.uniform(-1, 1), c.uy = planar ? 0.0 : spring * rng.uniform(-1, 1), c.uz = spring * rng.uniform(-1, 1);
  return c;
}

// The pair constants of law for a random pair: diameters in [1/sqrt(2), 1], masses d^3,
// and one in five pairs with a floor grain (infinite mass).
template <class Law>
std::array<double, Law::kPairConstants> random_pair(const Law& law, Rng& rng) {
  const double d_i = rng.uniform(0.7, 1.0), d_j = rng.uniform(0.7, 1.0);
  const double inv_j = rng.uniform(0.0, 1.0) < 0.2 ? 0.0 : 1.0 / (d_j * d_j * d_j);
  std::array<double, Law::kPairConstants> pair{};
  law.pair_constants(d_i, d_j, 1.0 / (d_i * d_i * d_i), inv_j, pair.data());
  return pair;
}

// Every lane of planar batches of 1..kContactBatch pairs against contact_force on one pair; returns
// how many lanes slid (their spring ends at the cap length mu |F_n| / k_t).
template <class Law>
std::size_t check_planar_lanes(const Law& law, std::uint64_t seed) {
  const double dt = 1e-3;
  Rng rng(seed);
  std::size_t sliding = 0, compared = 0;
  for (std::uint32_t count = 1; count <= kContactBatch; ++count) {
    ContactBatch<2, Law> batch;
    Case cases[kContactBatch];
    std::array<double, Law::kPairConstants> pairs[kContactBatch];
    for (std::uint32_t k = 0; k < count; ++k) {
      const Case c = cases[k] = random_case(rng, true);
      batch.rx[k] = c.rx, batch.rz[k] = c.rz, batch.dist2[k] = c.rx * c.rx + c.rz * c.rz, batch.reach[k] = c.reach;
      batch.vx[k] = c.vx, batch.vz[k] = c.vz, batch.lever[k] = c.ly, batch.ux[k] = c.ux, batch.uz[k] = c.uz;
      pairs[k] = random_pair(law, rng);
      for (std::size_t n = 0; n < Law::kPairConstants; ++n) batch.pair[n][k] = pairs[k][n];
    }
    batch.evaluate(count, law, dt);
    for (std::uint32_t k = 0; k < count; ++k) {
      const Case& c = cases[k];
      Vec2 spring{c.ux, c.uz};
      const PairForce<Planar> one =
          contact_force<Planar>({c.rx, c.rz}, c.reach, {c.vx, c.vz}, c.ly, spring, law, pairs[k], dt);
      EXPECT_TRUE(same_bits(one.force_on_i.x, batch.fx[k]) && same_bits(one.force_on_i.z, batch.fz[k]) &&
                  same_bits(one.normal_cross_tangential, batch.nxf[k]) && same_bits(spring.x, batch.ux[k]) &&
                  same_bits(spring.z, batch.uz[k]) && same_bits(one.overlap, batch.overlap[k]))
          << "batch of " << count << ", lane " << k;
      const double dist = std::hypot(c.rx, c.rz);
      const auto response = law.respond(one.overlap, (c.vx * c.rx + c.vz * c.rz) / dist, pairs[k]);
      const double cap = law.friction * std::fabs(response.normal_force);
      if (std::fabs(response.tangential_stiffness * std::hypot(spring.x, spring.z) - cap) <= 1e-9 * cap) ++sliding;
    }
    compared += count;
  }
  EXPECT_EQ(compared, kContactBatch * (kContactBatch + 1) / 2);
  return sliding;
}

// Every lane of spatial batches of 1..kContactBatch pairs against contact_force on one pair.
template <class Law>
void check_spatial_lanes(const Law& law, std::uint64_t seed) {
  const double dt = 1e-3;
  Rng rng(seed);
  for (std::uint32_t count = 1; count <= kContactBatch; ++count) {
    ContactBatch<3, Law> batch;
    Case cases[kContactBatch];
    std::array<double, Law::kPairConstants> pairs[kContactBatch];
    for (std::uint32_t k = 0; k < count; ++k) {
      const Case c = cases[k] = random_case(rng, false);
      batch.rx[k] = c.rx, batch.ry[k] = c.ry, batch.rz[k] = c.rz;
      batch.dist2[k] = c.rx * c.rx + c.ry * c.ry + c.rz * c.rz, batch.reach[k] = c.reach;
      batch.vx[k] = c.vx, batch.vy[k] = c.vy, batch.vz[k] = c.vz;
      batch.lx[k] = c.lx, batch.ly[k] = c.ly, batch.lz[k] = c.lz;
      batch.ux[k] = c.ux, batch.uy[k] = c.uy, batch.uz[k] = c.uz;
      pairs[k] = random_pair(law, rng);
      for (std::size_t n = 0; n < Law::kPairConstants; ++n) batch.pair[n][k] = pairs[k][n];
    }
    batch.evaluate(count, law, dt);
    for (std::uint32_t k = 0; k < count; ++k) {
      const Case& c = cases[k];
      Vec3 spring{c.ux, c.uy, c.uz};
      const PairForce<Spatial> one = contact_force<Spatial>({c.rx, c.ry, c.rz}, c.reach, {c.vx, c.vy, c.vz},
                                                            {c.lx, c.ly, c.lz}, spring, law, pairs[k], dt);
      EXPECT_TRUE(same_bits(one.force_on_i.x, batch.fx[k]) && same_bits(one.force_on_i.y, batch.fy[k]) &&
                  same_bits(one.force_on_i.z, batch.fz[k]) &&
                  same_bits(one.normal_cross_tangential.x, batch.tx[k]) &&
                  same_bits(one.normal_cross_tangential.y, batch.ty[k]) &&
                  same_bits(one.normal_cross_tangential.z, batch.tz[k]) && same_bits(spring.x, batch.ux[k]) &&
                  same_bits(spring.y, batch.uy[k]) && same_bits(spring.z, batch.uz[k]) &&
                  same_bits(one.overlap, batch.overlap[k]))
          << "batch of " << count << ", lane " << k;
      EXPECT_TRUE(std::isfinite(spring.x) && std::isfinite(spring.y) && std::isfinite(spring.z));
    }
  }
}

// Hertz-Mindlin with the default E and nu: the overlaps of random_case (up to 5 % of the
// reach) are large for it, which exercises the Coulomb cap.
HertzMindlinLaw hertz_law(double restitution) {
  ContactParameters p;
  p.law = proto::CONTACT_LAW_HERTZ_MINDLIN;
  p.restitution = restitution;
  return HertzMindlinLaw::derive(p);
}

class ContactBatchTest : public ::testing::TestWithParam<double> {};  // k_t / k_n

TEST_P(ContactBatchTest, PlanarLanesGiveTheBitsOfOnePair) {
  const std::size_t sliding = check_planar_lanes(testing::linear_law(1e4, GetParam(), 0.8, 0.8), 11);
  if (GetParam() > 0.0) {
    EXPECT_GT(sliding, 0U);  // both branches of the cap were exercised
  }
}

TEST_P(ContactBatchTest, SpatialLanesGiveTheBitsOfOnePair) {
  check_spatial_lanes(testing::linear_law(1e4, GetParam(), 0.8, 0.8), 12);
}

TEST(ContactBatchHertzMindlin, LanesGiveTheBitsOfOnePair) {
  for (const double e : {0.8, 0.3}) {
    const HertzMindlinLaw law = hertz_law(e);
    EXPECT_GT(check_planar_lanes(law, 13), 0U);
    check_spatial_lanes(law, 14);
  }
}

INSTANTIATE_TEST_SUITE_P(TangentialStiffness, ContactBatchTest, ::testing::Values(2.0 / 7.0, 2.0 / 3.0, 0.0));

// The sliding rescale of the shared code: a spring far past the cap ends at mu |F_n| / k_t,
// tangent to the contact (SPEC §3), and a just-formed contact (zero spring) with no
// tangential motion has no tangential force.
TEST(ContactLaw, SlidingSpringEndsAtTheCapLengthInTheTangentPlane) {
  const LinearLaw law = testing::linear_law(1e4, 2.0 / 7.0, 0.5, 0.8);
  Vec3 spring{0.0, 0.3, 0.0};  // k_t |u| = 857 against mu F_n = 0.5 * 1e4 * 0.01 = 50
  const PairForce<Spatial> f = contact_force<Spatial>({0, 0, 0.99}, 1.0, {}, {}, spring, law, {}, 1e-4);
  const double cap_length = law.friction * (law.normal_stiffness * 0.01) / law.tangential_stiffness;
  EXPECT_NEAR(std::hypot(spring.x, spring.y, spring.z), cap_length, 1e-15);
  EXPECT_EQ(spring.z, 0.0);
  EXPECT_NEAR(f.force_on_i.y, -law.friction * law.normal_stiffness * 0.01, 1e-12);
  Vec3 fresh{};
  const PairForce<Spatial> g = contact_force<Spatial>({0, 0, 0.99}, 1.0, {}, {}, fresh, law, {}, 1e-4);
  EXPECT_EQ(g.force_on_i.x, 0.0);
  EXPECT_EQ(g.force_on_i.y, 0.0);
  EXPECT_NEAR(g.force_on_i.z, law.normal_stiffness * 0.01, 1e-9);
}

TEST(WorldCheckpoint, PreviousFormatIsRefusedByName) {
  ByteWriter out;
  out.put<std::uint32_t>(0x31574650);  // "PFW1"
  out.put<std::uint64_t>(0);
  const std::string bytes = out.take();
  try {
    deserialize_world(bytes, 1);
    FAIL() << "a format 1 checkpoint was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("format 1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pileflow::dem

// The Hertz-Mindlin law (core/dem/laws/hertz_mindlin.h) against its closed forms:
// the elastic Hertz force and contact time, Mindlin's no-slip tangential stiffness, a
// restitution independent of the impact speed (the damped overlap equation is scale
// free), energy conserved in an elastic collision, and the law chosen from a scene file.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/dem/contact_batch.h"
#include "core/dem/scene.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

constexpr double kYoung = 1e6, kPoisson = 0.25;

// E* and G* of two grains of one material, from E and nu (Johnson, Contact Mechanics,
// 1985, eqs. 4.23 and 7.9): 1/E* = 2 (1 - nu^2) / E, 1/G* = 2 (2 - nu) / G, G = E / (2 (1 + nu)).
double effective_modulus() { return kYoung / (2.0 * (1.0 - kPoisson * kPoisson)); }
double effective_shear_modulus() { return kYoung / (2.0 * (1.0 + kPoisson)) / (2.0 * (2.0 - kPoisson)); }

// The elastic Hertz contact time of a pair of reduced mass m and radius R meeting at v0:
// t = 2 (delta_max / v0) Int_0^1 (1 - x^(5/2))^(-1/2) dx, delta_max = (5 m v0^2 / (4 K))^(2/5),
// K = (4/3) E* sqrt(R), and the integral is sqrt(pi) Gamma(7/5) / Gamma(9/10) = 1.4716.
double hertz_contact_time(double reduced_mass, double reduced_radius, double v0) {
  const double k = 4.0 / 3.0 * effective_modulus() * std::sqrt(reduced_radius);
  const double delta_max = std::pow(5.0 * reduced_mass * v0 * v0 / (4.0 * k), 0.4);
  const double integral = std::sqrt(std::numbers::pi) * std::tgamma(1.4) / std::tgamma(0.9);
  return 2.0 * delta_max / v0 * integral;
}

ContactParameters hertz(double restitution) {
  ContactParameters p;
  p.law = proto::CONTACT_LAW_HERTZ_MINDLIN;
  p.youngs_modulus = kYoung;
  p.poisson_ratio = kPoisson;
  p.restitution = restitution;
  return p;
}

TEST(HertzMindlin, ScaleFreeElasticImpactHasTheClosedFormDuration) {
  const ScaleFreeImpact elastic = hertz_scale_free_impact(0.0);
  const double closed = 2.0 * std::pow(1.25, 0.4) * std::sqrt(std::numbers::pi) * std::tgamma(1.4) / std::tgamma(0.9);
  EXPECT_NEAR(elastic.duration, closed, 1e-8);
  EXPECT_NEAR(elastic.restitution, 1.0, 1e-9);
  // The closed-form damping ratio gives the requested restitution in the direct solution
  // of the damped equation (RK4 at step 1e-4: agreement to a few 1e-7).
  for (const double e : {0.9, 0.7, 0.5, 0.3, 0.1, kMinimumHertzRestitution}) {
    EXPECT_NEAR(hertz_scale_free_impact(hertz_damping_ratio(e)).restitution, e, 1e-6) << e;
  }
}

TEST(HertzMindlin, StaticForcesAreHertzAndMindlin) {
  const HertzMindlinLaw law = HertzMindlinLaw::derive(hertz(0.8));
  const double d_i = 1.0, d_j = 0.8, overlap = 2e-3;
  const double r_star = (d_i / 2) * (d_j / 2) / (d_i / 2 + d_j / 2);
  std::array<double, 2> pair{};
  law.pair_constants(d_i, d_j, 1.0, 1.0 / (d_j * d_j * d_j), pair.data());
  // At rest: F_n = (4/3) E* sqrt(R*) delta^(3/2), no tangential force.
  const double reach = 0.5 * (d_i + d_j);
  Vec3 spring{};
  const PairForce<Spatial> rest = contact_force<Spatial>({0, 0, reach - overlap}, reach, {}, {}, spring, law, pair, 1e-4);
  const double hertz_force = 4.0 / 3.0 * effective_modulus() * std::sqrt(r_star) * std::pow(overlap, 1.5);
  EXPECT_NEAR(rest.force_on_i.z, hertz_force, 1e-12 * hertz_force);
  EXPECT_EQ(rest.force_on_i.x, 0.0);
  // A tangential slip of xi (well below the Coulomb cap) is held by k_t = 8 G* sqrt(R* delta).
  const double xi = 1e-6, dt = 1e-4;
  const PairForce<Spatial> sheared =
      contact_force<Spatial>({0, 0, reach - overlap}, reach, {xi / dt, 0, 0}, {}, spring, law, pair, dt);
  const double k_t = 8.0 * effective_shear_modulus() * std::sqrt(r_star * overlap);
  EXPECT_NEAR(spring.x, xi, 1e-15);
  EXPECT_NEAR(sheared.force_on_i.x, -k_t * xi, 1e-9 * k_t * xi);
  ASSERT_LT(k_t * xi, law.friction * hertz_force);
}

struct Impact {
  double restitution, duration;
};

// Two free spheres (d = 1 and d = db) approach at relative speed v0, no gravity; dt is
// 1/500 of the elastic Hertz time of this impact.
Impact collide(double e, double v0, double db) {
  WorldConfig cfg;
  cfg.dimension = 3;
  cfg.law = derive_contact_law(hertz(e));
  const double m_star = db * db * db / (1.0 + db * db * db);
  const double r_star = 0.5 * db / (1.0 + db);  // (1/2)(db/2) / ((1 + db)/2)
  cfg.dt = hertz_contact_time(m_star, r_star, v0) / 500.0;
  cfg.gravity = 0.0;
  World w(cfg);
  const double reach = 0.5 * (1.0 + db);
  const auto a = w.add_grain({-reach - 5.0 * v0 * cfg.dt, 0, 0}, {v0, 0, 0}, {}, 1.0, GrainKind::free);
  const auto b = w.add_grain({0, 0, 0}, {}, {}, db, GrainKind::free);
  double touching = 0.0;
  for (int k = 0; k < 100000; ++k) {
    w.step();
    const double dist = testing::position(w, b).x - testing::position(w, a).x;
    if (dist <= reach) touching += cfg.dt;
    if (touching > 0 && dist > reach) break;
  }
  const double v_rel = testing::velocity(w, a).x - testing::velocity(w, b).x;
  return {-v_rel / v0, touching};
}

TEST(HertzMindlin, ElasticImpactLastsTheHertzTime) {
  for (const double v0 : {0.3, 1.0, 3.0}) {
    for (const double db : {1.0, 0.75}) {
      const Impact got = collide(1.0, v0, db);
      const double m_star = db * db * db / (1.0 + db * db * db);
      const double expected = hertz_contact_time(m_star, 0.5 * db / (1.0 + db), v0);
      EXPECT_NEAR(got.duration, expected, 0.005 * expected) << "v0 " << v0 << " db " << db;
      EXPECT_NEAR(got.restitution, 1.0, 1e-3) << "v0 " << v0 << " db " << db;
    }
  }
}

TEST(HertzMindlin, RestitutionIsTheRequestedOneAtEveryImpactSpeed) {
  for (const double e : {0.9, 0.7, 0.4}) {
    const Impact slow = collide(e, 0.3, 1.0);
    for (const double v0 : {0.3, 1.0, 3.0}) {
      const Impact got = collide(e, v0, v0 == 1.0 ? 0.75 : 1.0);
      EXPECT_NEAR(got.restitution, e, 3e-3) << "e " << e << " v0 " << v0;
    }
    // Scale free: the damped contact time scales as v0^(-1/5) as the elastic one does.
    const Impact fast = collide(e, 3.0, 1.0);
    EXPECT_NEAR(fast.duration / slow.duration, std::pow(10.0, -0.2), 0.01) << "e " << e;
  }
}

// The stored energy (2/5) K delta^(5/2) is the potential of the Hertz force: kinetic plus
// elastic energy stays constant through an elastic, frictionless oblique collision, to the
// O(dt^2) of velocity Verlet. (A Mindlin spring whose stiffness follows the overlap is not
// conservative, and Coulomb slip dissipates, so friction is off here.)
TEST(HertzMindlin, ElasticCollisionConservesEnergyThroughTheContact) {
  ContactParameters p = hertz(1.0);
  p.friction = 0.0;
  WorldConfig cfg;
  cfg.dimension = 3;
  cfg.law = derive_contact_law(p);
  cfg.dt = collision_time(cfg.law) / 100.0;
  cfg.gravity = 0.0;
  World w(cfg);
  w.add_grain({-1.0, 0, 0.3}, {1.0, 0, 0}, {0, 2.0, 0}, 1.0, GrainKind::free);
  w.add_grain({0.2, 0, 0}, {}, {}, 0.8, GrainKind::free);
  w.prepare();
  const double start = w.energies().total();
  double worst = 0.0, most_elastic = 0.0;
  for (int k = 0; k < 4000; ++k) {  // contact from t = 0.3 for about 0.015 (dt = 1.4e-4)
    w.step();
    const Energies e = w.energies();
    worst = std::max(worst, std::fabs(e.total() - start));
    most_elastic = std::max(most_elastic, e.elastic);
  }
  EXPECT_GT(most_elastic, 0.05 * start);  // the contact happened and stored energy
  EXPECT_LT(worst, 1e-3 * start);
}

TEST(HertzMindlin, SceneFileChoosesTheLaw) {
  const auto scene = [](nlohmann::json contact) {
    return nlohmann::json{{"dimension", 3},
                          {"contact", contact},
                          {"gravity", 0.0},
                          {"duration", 0.1},
                          {"grains", {{{"x", {0, 0, 0}}}, {{"x", {0.99, 0, 0}}}}}};
  };
  const ParsedScene parsed =
      parse_scene(scene({{"law", "hertz_mindlin"}, {"youngs_modulus", 2e6}, {"poisson_ratio", 0.3}}), 1);
  ASSERT_TRUE(std::holds_alternative<HertzMindlinLaw>(parsed.scene.config.law));
  const auto& law = std::get<HertzMindlinLaw>(parsed.scene.config.law);
  EXPECT_NEAR(law.normal_factor, 4.0 / 3.0 * 2e6 / (2.0 * (1.0 - 0.09)), 1e-6);
  EXPECT_TRUE(std::holds_alternative<LinearLaw>(parse_scene(scene(nlohmann::json::object()), 1).scene.config.law));

  const auto message = [&](nlohmann::json contact) {
    try {
      parse_scene(scene(contact), 1);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string linear_key = message({{"law", "hertz_mindlin"}, {"k_n", 1e4}});
  EXPECT_NE(linear_key.find("contact.k_n (a parameter of the linear law)"), std::string::npos) << linear_key;
  const std::string unknown = message({{"law", "hertz"}});
  EXPECT_NE(unknown.find("contact.law"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("linear, hertz_mindlin"), std::string::npos) << unknown;
  const std::string sticky = message({{"law", "hertz_mindlin"}, {"restitution", 0.01}});
  EXPECT_NE(sticky.find("contact.restitution = 0.01"), std::string::npos) << sticky;
  const std::string range = message({{"law", "hertz_mindlin"}, {"poisson_ratio", 0.7}});
  EXPECT_NE(range.find("contact.poisson_ratio = 0.7: allowed [0, 0.5]"), std::string::npos) << range;
}

}  // namespace
}  // namespace pileflow::dem

// Contact history must survive neighbour-list rebuilds, re-sorting of grains, removal of
// other grains and checkpoint/restart, bit for bit (SPEC §3); blow-ups are reported.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/dem/blowup.h"
#include "core/dem/checkpoint.h"
#include "core/dem/pile.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof(Vec3)) == 0; }

// Two grains in a long sticking contact (a grain rolling/sliding on a fixed grain under
// gravity) plus bystanders far away, which the variants below disturb.
struct Scene {
  World world;
  std::uint64_t roller = 0, far_a = 0, far_b = 0;
};

Scene make_scene(int dim) {
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  Scene s{World(cfg)};
  s.world.add_grain({0, 0, -50.0}, {}, {}, 100.0, GrainKind::floor);
  s.roller = s.world.add_grain({0, 0, 0.5 - 1e-4}, {0.3, 0, 0}, {}, 0.9, GrainKind::free);
  s.far_a = s.world.add_grain({30.0, 0, 5.0}, {}, {}, 0.8, GrainKind::free);
  s.far_b = s.world.add_grain({-30.0, 0, 5.0}, {}, {}, 0.8, GrainKind::free);
  return s;
}

class History : public ::testing::TestWithParam<int> {};

TEST_P(History, SurvivesRebuildsResortingRemovalAndRestart) {
  const int dim = GetParam();
  constexpr int kSteps = 3000;
  Scene reference = make_scene(dim);
  for (int k = 0; k < kSteps; ++k) reference.world.step();
  const Vec3 x_ref = testing::position(reference.world, reference.roller);
  const Vec3 w_ref = testing::spin(reference.world, reference.roller);
  // The contact really carried a tangential spring all along.
  ASSERT_GT(std::fabs(w_ref.y), 0.1);

  Scene rebuilt = make_scene(dim);
  for (int k = 0; k < kSteps; ++k) {
    rebuilt.world.request_rebuild();  // rebuild and re-sort before every force evaluation
    rebuilt.world.step();
  }
  EXPECT_GE(rebuilt.world.neighbour_rebuilds(), static_cast<std::uint64_t>(kSteps));
  EXPECT_TRUE(same_bits(testing::position(rebuilt.world, rebuilt.roller), x_ref));
  EXPECT_TRUE(same_bits(testing::spin(rebuilt.world, rebuilt.roller), w_ref));

  Scene removed = make_scene(dim);
  for (int k = 0; k < kSteps; ++k) {
    if (k == kSteps / 3) removed.world.remove_grain(removed.far_a);
    if (k == 2 * kSteps / 3) removed.world.remove_grain(removed.far_b);
    removed.world.step();
  }
  EXPECT_EQ(removed.world.removed().count, 2U);
  EXPECT_TRUE(same_bits(testing::position(removed.world, removed.roller), x_ref));
  EXPECT_TRUE(same_bits(testing::spin(removed.world, removed.roller), w_ref));

  Scene first_half = make_scene(dim);
  for (int k = 0; k < kSteps / 2; ++k) first_half.world.step();
  const std::string bytes = serialize_world(first_half.world);
  World restarted = deserialize_world(bytes, 1);
  for (int k = kSteps / 2; k < kSteps; ++k) restarted.step();
  EXPECT_EQ(restarted.state_hash(), reference.world.state_hash());
}

// A pile on a vibrating floor whose grains leave past the rim, threaded even at this size.
World vibrating_pile(int dim, int threads) {
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  cfg.floor.amplitude = 0.08;
  cfg.floor.angular_frequency = 2 * 3.14159265358979 * 1.43;
  cfg.floor.ramp_duration = 2.0;
  cfg.skin = 0.3 + cfg.floor.max_excursion();
  const double radius = dim == 2 ? 20.0 : 7.0;
  cfg.removal_radius = radius;
  World w(cfg, threads);
  w.set_parallel_minimum(0);  // thread even this small scene
  build_floor(w, radius);
  Rng rng(11);
  FillSpec fill;
  fill.radius = radius;
  fill.packing_fraction = dim == 2 ? 0.75 : 0.55;
  fill_pile(w, fill, rng);
  return w;
}

bool same_bits(const Array<Vec3>& a, const Array<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

TEST_P(History, PileStateIsIdenticalForOneTwoAndThreeThreadsAndAfterRestart) {
  const int dim = GetParam();
  const auto build = [&](int threads) { return vibrating_pile(dim, threads); };
  World one = build(1);
  World two = build(2);
  // Three threads: more than two cores, and runs that start at odd blocks.
  World three = build(3);
  EXPECT_EQ(one.state_hash(), two.state_hash());
  one.advance_to(5.0);
  two.advance_to(5.0);
  three.advance_to(5.0);
  EXPECT_EQ(one.state_hash(), two.state_hash());
  EXPECT_EQ(one.state_hash(), three.state_hash());
  World restarted = deserialize_world(serialize_world(one), 2);
  restarted.set_parallel_minimum(0);
  one.advance_to(10.0);
  restarted.advance_to(10.0);
  two.advance_to(10.0);
  EXPECT_GT(one.removed().count + one.contacts().size(), 0U);
  EXPECT_EQ(one.state_hash(), two.state_hash());
  EXPECT_EQ(one.state_hash(), restarted.state_hash());
}

// Fetching ahead of the cache (on by default only for 3D worlds of 1e5 grains or more)
// only asks the processor for data early: the state is the same bit for bit with it. (A 2D
// step fetches nothing ahead; there this checks that the setting changes nothing.)
TEST_P(History, FetchingAheadChangesNothing) {
  const int dim = GetParam();
  for (const int threads : {1, 2}) {
    World plain = vibrating_pile(dim, threads);
    World fetching = vibrating_pile(dim, threads);
    fetching.set_fetch_ahead_minimum(0);
    plain.advance_steps(2000);
    fetching.advance_steps(2000);
    EXPECT_GT(plain.neighbour_rebuilds(), 5U);
    EXPECT_EQ(fetching.state_hash(), plain.state_hash()) << threads << " threads";
  }
}

// advance_steps and advance_to give a step's closing half kick in the next step's first
// pass; the states they leave must be those of as many single steps, bit for bit, forces
// and torques included (the next step and a checkpoint start from them).
TEST_P(History, AdvancingGivesTheStateOfSingleSteps) {
  const int dim = GetParam();
  // Advancing takes the steps between two rebuilds in one team of threads.
  for (const int threads : {1, 2, 3}) {
    World single = vibrating_pile(dim, threads);
    World advanced = vibrating_pile(dim, threads);
    World to_time = vibrating_pile(dim, threads);
    constexpr std::uint64_t kSteps = 4000;  // past the ramp and many rebuilds
    const std::uint64_t start = single.steps();
    for (std::uint64_t k = 0; k < kSteps; ++k) single.step();
    advanced.advance_steps(1);
    advanced.advance_steps(kSteps / 2 - 1);
    advanced.advance_steps(kSteps / 2);
    to_time.advance_to(to_time.time() + (static_cast<double>(kSteps) - 0.5) * to_time.config().dt);
    ASSERT_EQ(single.steps(), start + kSteps);
    ASSERT_EQ(advanced.steps(), start + kSteps);
    ASSERT_EQ(to_time.steps(), start + kSteps);
    EXPECT_GT(single.neighbour_rebuilds(), 10U);
    for (const World* w : {&advanced, &to_time}) {
      EXPECT_EQ(w->state_hash(), single.state_hash()) << threads << " threads";
      EXPECT_TRUE(same_bits(w->grains().force, single.grains().force)) << threads << " threads";
      EXPECT_TRUE(same_bits(w->grains().torque, single.grains().torque)) << threads << " threads";
    }
  }
}

// A 2D world steps on a copy of its state in the plane's components, which reading the
// state copies back and the next step copies over again; reading the state between steps
// must not change a bit of what follows (3D, which steps on the arrays themselves, too).
TEST_P(History, ReadingTheStateBetweenStepsChangesNothing) {
  const int dim = GetParam();
  World quiet = vibrating_pile(dim, 2);
  World watched = vibrating_pile(dim, 2);
  constexpr int kSteps = 3000;  // past the ramp and many rebuilds
  double heights = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    quiet.step();
    if (k % 3 == 0) {
      watched.step();
    } else {
      watched.advance_steps(1);
    }
    if (k % 7 == 0) heights += watched.grains().position[0].z;
    if (k % 11 == 0) heights += watched.energies().kinetic;
    if (k % 13 == 0) {
      watched.request_rebuild();
      quiet.request_rebuild();
    }
  }
  EXPECT_TRUE(std::isfinite(heights));
  EXPECT_GE(quiet.neighbour_rebuilds(), static_cast<std::uint64_t>(kSteps / 13));  // the forced ones at least
  EXPECT_EQ(watched.state_hash(), quiet.state_hash());
  EXPECT_TRUE(same_bits(watched.grains().force, quiet.grains().force));
  EXPECT_TRUE(same_bits(watched.grains().torque, quiet.grains().torque));
}

TEST_P(History, TruncatedCheckpointIsRefused) {
  Scene s = make_scene(GetParam());
  s.world.step();
  std::string bytes = serialize_world(s.world);
  EXPECT_THROW(deserialize_world(bytes.substr(0, bytes.size() / 2), 1), std::runtime_error);
  bytes[0] ^= 0x5a;
  EXPECT_THROW(deserialize_world(bytes, 1), std::runtime_error);
}

// A contact range that runs past the pairs and comes back (pair_begin[1] above the pair
// count): refused, not read past the end (the fuzzer's find in world format 2; its input no
// longer decodes in format 3, so the case is built here).
TEST_P(History, ContactRangePastThePairsIsRefused) {
  Scene s = make_scene(GetParam());
  s.world.step();
  const World& w = s.world;
  ASSERT_GT(w.contacts().size(), 0U);
  std::string bytes = serialize_world(w);
  // The writer's layout (core/dem/checkpoint.cpp): the offset of pair_begin's values.
  std::size_t at = sizeof(std::uint32_t) + sizeof(WorldConfig) + 4 * sizeof(std::uint64_t) + 2 * sizeof(bool) +
                   sizeof(RemovalTally) + sizeof(std::uint64_t);  // pending_removal_ is empty
  Grains::each_array(w.grains(), [&](const auto& v) {
    at += sizeof(std::uint64_t) + v.size() * sizeof(typename std::decay_t<decltype(v)>::value_type);
  });
  const std::size_t pairs = w.contacts().size();
  at += 4 * sizeof(std::uint64_t) + pairs * (2 * sizeof(std::uint32_t) + sizeof(Vec3) + sizeof(std::uint8_t));
  std::uint64_t count = 0;
  std::memcpy(&count, bytes.data() + at, sizeof count);
  ASSERT_EQ(count, w.grains().size() + 1) << "pair_begin not where the layout puts it";
  const auto past = static_cast<std::uint32_t>(pairs + 1000);
  std::memcpy(bytes.data() + at + sizeof count + sizeof(std::uint32_t), &past, sizeof past);
  try {
    deserialize_world(bytes, 1);
    FAIL() << "a contact range past the pairs was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("contact ranges"), std::string::npos) << e.what();
  }
}

// A world's blow-up, stepped to t = 1 one step at a time (no next half step within the
// force stage, no run of steps in one team of threads): its report ("" if none).
std::string blow_up_stepping(World& w) {
  try {
    while (w.time() < 1.0) w.step();
  } catch (const BlowUp& e) {
    return e.what();
  }
  return "";
}

// The same world advanced to t = 1 on one thread and on two must blow up with the same
// report, and be left at the same step.
template <class Make>
void expect_the_same_blow_up_advancing(const Make& make, const std::string& report, std::uint64_t step) {
  for (const int threads : {1, 2}) {
    World w = make(threads);
    try {
      w.advance_to(1.0);
      ADD_FAILURE() << "no blow-up reported on " << threads << " threads";
    } catch (const BlowUp& e) {
      EXPECT_EQ(std::string(e.what()), report) << threads << " threads";
      EXPECT_EQ(w.steps(), step) << threads << " threads";
    }
  }
}

TEST_P(History, BlowUpNamesStepGrainAndQuantity) {
  const int dim = GetParam();
  // A very soft contact hit hard: the overlap passes the limit.
  WorldConfig cfg = testing::config(dim, 1e2, 2.0 / 7.0, 0.8, 0.8, 20.0);
  const auto collision = [&](int threads) {
    World w(cfg, threads);
    w.set_parallel_minimum(0);  // thread even one pair
    w.add_grain({-1.05, 0, 0}, {50.0, 0, 0}, {}, 1.0, GrainKind::free);
    w.add_grain({0, 0, 0}, {}, {}, 1.0, GrainKind::free);
    return w;
  };
  World single = collision(1);
  const std::string report = blow_up_stepping(single);
  EXPECT_NE(report.find("step"), std::string::npos) << report;
  EXPECT_NE(report.find("grain"), std::string::npos) << report;
  EXPECT_NE(report.find("overlap"), std::string::npos) << report;
  expect_the_same_blow_up_advancing(collision, report, single.steps());
  World nan_world(cfg);
  nan_world.add_grain({0, 0, 0}, {std::nan(""), 0, 0}, {}, 1.0, GrainKind::free);
  try {
    nan_world.step();
    FAIL() << "no blow-up reported";
  } catch (const BlowUp& e) {
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos);
    EXPECT_EQ(e.grain_id(), 0U);
  }
}

// A blow-up many steps after the last rebuild, where advancing takes the steps in one
// run of the force stage (World::compute_forces): reported at its own step, with the
// same words, on one thread and on two, as stepping one step at a time reports it. A
// grain set down on a fixed one under gravity; its overlap would pass 0.01 d at rest and
// about twice that at the first compression, beyond the limit of 0.015 set here.
TEST_P(History, BlowUpWithinARunOfStepsIsReportedAtItsStep) {
  const int dim = GetParam();
  WorldConfig cfg = testing::config(dim, 1e2, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  cfg.max_overlap_fraction = 0.015;
  const auto landing = [&](int threads) {
    World w(cfg, threads);
    w.set_parallel_minimum(0);  // thread even one pair
    w.add_grain({0, 0, -50.0}, {}, {}, 100.0, GrainKind::floor);
    w.add_grain({0, 0, 0.5}, {}, {}, 1.0, GrainKind::free);
    return w;
  };
  World single = landing(1);
  const std::string report = blow_up_stepping(single);
  EXPECT_NE(report.find("overlap"), std::string::npos) << report;
  EXPECT_EQ(single.neighbour_rebuilds(), 1U) << "the blow-up must come between rebuilds";
  EXPECT_GT(single.steps(), 5U);
  expect_the_same_blow_up_advancing(landing, report, single.steps());
}

INSTANTIATE_TEST_SUITE_P(Dimensions, History, ::testing::Values(2, 3),
                         [](const auto& info) { return std::to_string(info.param) + "D"; });

}  // namespace
}  // namespace pileflow::dem

// The candidate list of a rebuild against every pair counted by brute force: it must hold
// each pair closer than contact plus its skin (the floor's excursion on top for a pair with
// a floor grain), and no pair beyond that, once, grouped by first grain in increasing
// second grain. The search tests a vector of candidates at once with padded tails; grains
// of mixed sizes, floor grains (which never pair with each other) and the edges of the
// grid are all in these piles.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <utility>

#include "core/dem/pile.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

World shaken_pile(int dim, int threads) {
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.5, 0.7, 20.0, 1.0);
  cfg.floor.amplitude = 0.08;
  cfg.floor.angular_frequency = 2 * 3.14159265358979 * 1.43;
  cfg.floor.ramp_duration = 1.0;
  const double radius = dim == 2 ? 16.0 : 6.0;
  World w(cfg, threads);
  w.set_parallel_minimum(0);  // the threaded search even at this size
  build_floor(w, radius);
  Rng rng(29);
  FillSpec fill;
  fill.radius = radius;
  fill.packing_fraction = dim == 2 ? 0.75 : 0.55;
  fill.min_diameter = 0.5;  // a wide spread of sizes: pair reaches differ a lot
  fill_pile(w, fill, rng);
  return w;
}

// Checks the list a rebuild just made: after a step whose rebuild was requested, the
// positions are those the rebuild saw (the drift comes before it in a step).
void expect_list_matches_brute_force(const World& w) {
  const Grains& g = w.grains();
  const ContactList& list = w.contacts();
  const double skin = w.config().skin;
  const double floor_skin = skin + w.config().floor.max_excursion();
  const std::size_t n = g.size();
  std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
  for (std::size_t p = 0; p < list.size(); ++p) {
    ASSERT_LT(list.first[p], list.second[p]) << "pair " << p;
    if (p > 0) {
      const bool ordered = list.first[p - 1] < list.first[p] ||
                           (list.first[p - 1] == list.first[p] && list.second[p - 1] < list.second[p]);
      ASSERT_TRUE(ordered) << "pair " << p << " is out of order";
    }
    listed.emplace(list.first[p], list.second[p]);
  }
  ASSERT_EQ(list.pair_begin.size(), n + 1);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t p = list.pair_begin[i]; p < list.pair_begin[i + 1]; ++p) ASSERT_EQ(list.first[p], i);
  }
  // Pairs within a rounding of the limit may go either way.
  constexpr double kRounding = 1e-9;
  std::size_t within = 0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!may_pair(g.kind[i], g.kind[j])) {
        EXPECT_EQ(listed.count({i, j}), 0U) << "floor grains " << i << " and " << j << " are listed";
        continue;
      }
      const bool with_floor = follows_floor(g.kind[i]) || follows_floor(g.kind[j]);
      const double limit = 0.5 * (g.diameter[i] + g.diameter[j]) + (with_floor ? floor_skin : skin);
      const double r = norm(g.position[i] - g.position[j]);
      const bool is_listed = listed.count({i, j}) == 1;
      if (r < limit - kRounding) {
        ++within;
        EXPECT_TRUE(is_listed) << "grains " << i << ", " << j << " at " << r << " < " << limit << " are missing";
      } else if (r > limit + kRounding) {
        EXPECT_FALSE(is_listed) << "grains " << i << ", " << j << " at " << r << " > " << limit << " are listed";
      }
    }
  }
  EXPECT_EQ(within, list.size());  // and nothing else (no pair sits within a rounding of its limit here)
}

class Neighbours : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(Neighbours, ListHoldsEveryPairWithinItsSkinAndNoOther) {
  const auto [dim, threads] = GetParam();
  World w = shaken_pile(dim, threads);
  ASSERT_GT(w.free_grain_count(), 100U);
  // At rest, then shaken (floor pairs carry the excursion in their skin), then later on.
  for (const int steps : {1, 1500, 1500}) {
    for (int k = 0; k + 1 < steps; ++k) w.step();
    w.request_rebuild();
    w.step();
    expect_list_matches_brute_force(w);
  }
}

INSTANTIATE_TEST_SUITE_P(SpacesAndThreads, Neighbours,
                         ::testing::Combine(::testing::Values(2, 3), ::testing::Values(1, 2)),
                         [](const auto& info) {
                           return std::to_string(std::get<0>(info.param)) + "D_" +
                                  std::to_string(std::get<1>(info.param)) + "threads";
                         });

}  // namespace
}  // namespace pileflow::dem

// Grains::reorder, the gather of every per-grain array at a rebuild (core/dem/grains.h):
// new index k holds what old index order[k] held, in every array, whether the arrays are
// gathered together (small piles) or one at a time (arrays on huge pages), on one thread
// or two, and an order shorter than the grains removes the ones it leaves out.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/dem/grains.h"

namespace pileflow::dem {
namespace {

// Grain i's values: distinct per array and per grain, exact in double.
Grains numbered(std::size_t n) {
  Grains g;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = static_cast<double>(i);
    const GrainKind kind = i % 3 == 0 ? GrainKind::floor : GrainKind::free;
    g.push_back(1000 + i, kind, {x, x + 0.25, x + 0.5}, {-x, 2 * x, 3 * x}, {x, -x, 0.5 * x}, 1.0 + x * 1e-6, 1.0 / (1.0 + x),
                2.0 / (1.0 + x));
    g.force.back() = {x + 1, x + 2, x + 3};
    g.torque.back() = {x - 1, x - 2, x - 3};
    g.owner.back() = static_cast<std::uint32_t>(n - 1 - i);
  }
  return g;
}

void expect_gathered(const Grains& before, const Grains& after, const std::vector<std::uint32_t>& order) {
  ASSERT_EQ(after.size(), order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::uint32_t i = order[k];
    ASSERT_EQ(after.id[k], before.id[i]) << k;
    ASSERT_EQ(after.kind[k], before.kind[i]) << k;
    ASSERT_EQ(after.position[k].y, before.position[i].y) << k;
    ASSERT_EQ(after.velocity[k].z, before.velocity[i].z) << k;
    ASSERT_EQ(after.spin[k].x, before.spin[i].x) << k;
    ASSERT_EQ(after.force[k].z, before.force[i].z) << k;
    ASSERT_EQ(after.torque[k].y, before.torque[i].y) << k;
    ASSERT_EQ(after.diameter[k], before.diameter[i]) << k;
    ASSERT_EQ(after.inverse_mass[k], before.inverse_mass[i]) << k;
    ASSERT_EQ(after.inverse_inertia[k], before.inverse_inertia[i]) << k;
    ASSERT_EQ(after.floor_base_z[k], before.floor_base_z[i]) << k;
    ASSERT_EQ(after.owner[k], before.owner[i]) << k;
  }
}

TEST(Grains, ReorderGathersEveryArrayTogetherOrOneAtATime) {
  // 1,000 grains: every array below 2 MiB, gathered together; 100,000: the Vec3 arrays
  // (2.4 MB) on huge pages, gathered one at a time.
  for (const std::size_t n : {std::size_t{1000}, std::size_t{100000}}) {
    ASSERT_EQ(HugePageAllocator<Vec3>::huge(n), n == 100000);
    const Grains before = numbered(n);
    // Every third grain removed, the rest in a scrambled order (a stride prime to n).
    std::vector<std::uint32_t> order;
    for (std::size_t k = 0; k < n; ++k) {
      const auto i = static_cast<std::uint32_t>((k * 7919) % n);
      if (i % 3 != 1) order.push_back(i);
    }
    for (const int threads : {1, 2}) {
      Grains after = before;
      after.reorder(order, threads);
      expect_gathered(before, after, order);
    }
  }
}

}  // namespace
}  // namespace pileflow::dem

// The force stage's visiting order (core/dem/block_sweep.h), checked over every way of
// cutting a row of blocks into the runs of a team: each block once; each odd block after
// both its even neighbours, in its own thread's order or by waiting for the other thread's
// signal; every wait answered by a signal; and no thread waiting before it has given its
// own signals, so no two threads can wait for each other. These are what make the forces
// the same bits at any thread count (every grain sums its contributions in one order) and
// free of data races (two blocks that write one grain never run at once).
#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

#include "core/dem/block_sweep.h"
#include "core/dem/rng.h"

namespace pileflow::dem {
namespace {

// Checks a team's orders for the runs cut at `cuts` (cuts[0] = 0, cuts.back() = blocks).
void check_team(const std::vector<std::size_t>& cuts) {
  const std::size_t blocks = cuts.back();
  std::string where = "cuts";
  for (const std::size_t c : cuts) {
    where += ' ';
    where += std::to_string(c);
  }
  SCOPED_TRACE(where);
  const std::size_t team = cuts.size() - 1;
  std::vector<std::vector<BlockVisit>> orders(team);
  std::vector<int> owner(blocks, -1), position(blocks, -1), visits(blocks, 0);
  std::vector<bool> signalled(blocks, false);
  for (std::size_t t = 0; t < team; ++t) {
    block_sweep(cuts[t], cuts[t + 1], blocks, orders[t]);
    for (std::size_t q = 0; q < orders[t].size(); ++q) {
      const BlockVisit& v = orders[t][q];
      ASSERT_GE(v.block, cuts[t]);
      ASSERT_LT(v.block, cuts[t + 1]);
      ++visits[v.block];
      owner[v.block] = static_cast<int>(t);
      position[v.block] = static_cast<int>(q);
      if (v.signal) signalled[v.block] = true;
    }
  }
  for (std::size_t b = 0; b < blocks; ++b) ASSERT_EQ(visits[b], 1) << "block " << b;
  for (std::size_t t = 0; t < team; ++t) {
    bool waited = false;
    for (const BlockVisit& v : orders[t]) {
      const std::size_t b = v.block;
      if (v.signal) {
        EXPECT_FALSE(waited) << "block " << b << " signals after a wait";
        EXPECT_EQ(b % 2, 0U) << "odd block " << b << " signals";
      }
      waited = waited || v.wait_before || v.wait_after;
      if (b % 2 == 0) {
        EXPECT_FALSE(v.wait_before || v.wait_after) << "even block " << b << " waits";
        continue;
      }
      // An odd block: both even neighbours first.
      for (const std::size_t n : {b - 1, b + 1}) {
        if (n >= blocks) continue;
        const bool wait = n < b ? v.wait_before : v.wait_after;
        if (owner[n] == static_cast<int>(t)) {
          EXPECT_LT(position[n], position[b]) << "odd block " << b << " before its neighbour " << n;
          EXPECT_FALSE(wait) << "odd block " << b << " waits for its own thread's " << n;
        } else {
          EXPECT_TRUE(wait) << "odd block " << b << " does not wait for block " << n;
          EXPECT_TRUE(signalled[n]) << "block " << n << " is waited for but never signals";
        }
      }
      if (b + 1 >= blocks) {
        EXPECT_FALSE(v.wait_after) << "the last block " << b << " waits past the end";
      }
    }
  }
}

TEST(BlockSweep, EveryCutOfUpToTwelveBlocksIntoTwoOrThreeRunsIsSafe) {
  for (std::size_t blocks = 1; blocks <= 12; ++blocks) {
    for (std::size_t a = 0; a <= blocks; ++a) {
      check_team({0, a, blocks});
      for (std::size_t b = a; b <= blocks; ++b) check_team({0, a, b, blocks});
    }
  }
}

TEST(BlockSweep, RandomCutsOfManyBlocksAmongManyThreadsAreSafe) {
  Rng rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const auto blocks = static_cast<std::size_t>(1 + rng.uniform() * 200);
    const auto team = static_cast<std::size_t>(1 + rng.uniform() * 16);
    std::vector<std::size_t> cuts{0};
    for (std::size_t t = 1; t < team; ++t) {
      cuts.push_back(std::max(cuts.back(), static_cast<std::size_t>(rng.uniform() * static_cast<double>(blocks))));
    }
    cuts.push_back(blocks);
    check_team(cuts);
  }
}

TEST(BlockSweep, OneThreadVisitsEvenBlocksBeforeTheOddOnesBetweenThem) {
  std::vector<BlockVisit> order;
  block_sweep(0, 6, 6, order);
  std::vector<std::uint32_t> seen;
  for (const BlockVisit& v : order) {
    seen.push_back(v.block);
    EXPECT_FALSE(v.wait_before || v.wait_after || v.signal);
  }
  EXPECT_EQ(seen, (std::vector<std::uint32_t>{0, 2, 1, 4, 3, 5}));
}

}  // namespace
}  // namespace pileflow::dem

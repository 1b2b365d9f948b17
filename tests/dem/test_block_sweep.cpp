// The force stage's visiting order (core/dem/block_sweep.h), checked over every way of
// cutting a row of blocks into the runs of a team: each block's pairs once; each odd block
// after both its even neighbours, in its own thread's order or by waiting for the other
// thread's signal; every wait answered by a signal; signals in two tiers (an even block's
// before its thread waits for anything, an odd block's after waits for even blocks only, the
// drift entry's wait last), so no two threads can wait for each other; and, with the next
// step's first half done in the stage, every block's grains drifted once, after the pairs
// of both blocks that reach them, by the thread that owns them. These are what make the
// forces the same bits at any thread count (every grain sums its contributions in one
// order) and free of data races (two blocks that write one grain never run at once).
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
      if (!v.pairs) continue;
      ++visits[v.block];
      owner[v.block] = static_cast<int>(t);
      position[v.block] = static_cast<int>(q);
      if (v.signal) signalled[v.block] = true;
    }
  }
  for (std::size_t b = 0; b < blocks; ++b) ASSERT_EQ(visits[b], 1) << "block " << b;
  std::vector<int> drifted(blocks, 0);
  for (std::size_t t = 0; t < team; ++t) {
    const std::size_t first = cuts[t], end = cuts[t + 1];
    bool waited = false;
    for (std::size_t q = 0; q < orders[t].size(); ++q) {
      const BlockVisit& v = orders[t][q];
      const std::size_t b = v.block;
      if (!v.pairs) {
        // The drift entry: last, for an even first block after another thread's run.
        EXPECT_EQ(q + 1, orders[t].size()) << "drift entry for block " << b << " is not last";
        EXPECT_TRUE(b == first && b > 0 && b % 2 == 0) << "drift entry for block " << b;
        EXPECT_TRUE(v.wait_before && !v.wait_after && !v.signal && v.drift && !v.drift_next);
        EXPECT_NE(owner[b - 1], static_cast<int>(t));
        EXPECT_TRUE(signalled[b - 1]) << "drift entry waits for block " << b - 1 << ", which never signals";
        ++drifted[b];
        continue;
      }
      if (v.signal) {
        if (b % 2 == 0) {
          EXPECT_FALSE(waited) << "even block " << b << " signals after a wait";
        } else {
          EXPECT_TRUE(b + 1 == end && end < blocks) << "odd block " << b << " signals, not last before another run";
        }
      }
      waited = waited || v.wait_before || v.wait_after;
      // Drift ahead: a block's grains once the pairs of both blocks that reach them (b - 1
      // and b) are done, and only its own thread's. Block 0 has only its own; an odd
      // block comes after both even neighbours (checked below), so its grains and the next
      // block's are ready after it.
      if (v.drift) {
        ++drifted[b];
        EXPECT_TRUE(b == 0 || b % 2 == 1) << "even block " << b << " drifted after its own pairs only";
      }
      if (v.drift_next) {
        ASSERT_LT(b + 1, end) << "block " << b << " drifts the next run's block";
        ++drifted[b + 1];
        EXPECT_LT(position[b + 1], static_cast<int>(q)) << "block " << b + 1 << " drifted before its own pairs";
      }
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
  for (std::size_t b = 0; b < blocks; ++b) EXPECT_EQ(drifted[b], 1) << "block " << b << "'s grains drifted";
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

TEST(BlockSweep, AnOddLastBlockIsVisitedEarlyAndTheNextRunDriftsItsFirstBlock) {
  // Six blocks cut at 4: the first thread's last block (3) is odd, the second's first (4)
  // even. The first visits 2, then 3 (waiting for 4, which the second signals first) and
  // signals; the second drifts block 4 last, once 3 is done.
  std::vector<BlockVisit> order;
  block_sweep(0, 4, 6, order);
  std::vector<std::uint32_t> seen;
  for (const BlockVisit& v : order) seen.push_back(v.block);
  EXPECT_EQ(seen, (std::vector<std::uint32_t>{2, 3, 0, 1}));
  EXPECT_TRUE(order[1].wait_after && order[1].signal && !order[1].wait_before);
  block_sweep(4, 6, 6, order);
  ASSERT_EQ(order.size(), 3U);
  EXPECT_TRUE(order[0].block == 4 && order[0].signal && order[0].pairs);
  EXPECT_TRUE(order[1].block == 5 && !order[1].signal && order[1].pairs);
  EXPECT_TRUE(order[2].block == 4 && !order[2].pairs && order[2].wait_before);
}

}  // namespace
}  // namespace pileflow::dem

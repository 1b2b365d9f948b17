#include "core/dem/block_sweep.h"

namespace pileflow::dem {

void block_sweep(std::size_t first, std::size_t end, std::size_t blocks, std::vector<BlockVisit>& order) {
  order.clear();
  if (first >= end) return;
  // Block 0's grains after its own pairs; an odd block's and the next one's after the odd
  // block, unless the next one is the next run's (its drift entry).
  const auto visit = [&](std::size_t b, bool wait_before, bool wait_after, bool signal) {
    const bool odd = b % 2 == 1;
    order.push_back({static_cast<std::uint32_t>(b), wait_before, wait_after, signal, true, odd || b == 0,
                     odd && b + 1 < end});
  };
  // The even ends that the neighbours wait for, first.
  const bool last_signals = end < blocks && (end - 1) % 2 == 0;
  // (A run of one even block between two threads signals once, for both.)
  const bool first_signals = first > 0 && first % 2 == 0 && !(last_signals && first == end - 1);
  if (last_signals) visit(end - 1, false, false, true);
  if (first_signals) visit(first, false, false, true);
  // An odd last block before the next thread's run, early: the next thread drifts the
  // grains of its first block once this block is done.
  const bool hands_over = end < blocks && (end - 1) % 2 == 1;
  const bool even_before_last_early = hands_over && end - 1 > first;  // block end - 2, this run's
  if (even_before_last_early && !(first_signals && end - 2 == first)) visit(end - 2, false, false, false);
  if (hands_over) visit(end - 1, end - 1 == first, true, true);
  // Then in increasing order, each odd block right after its later even neighbour.
  for (std::size_t b = first + first % 2; b < end; b += 2) {
    const bool done_early =
        (last_signals && b == end - 1) || (first_signals && b == first) || (even_before_last_early && b == end - 2);
    if (!done_early) visit(b, false, false, false);
    if (b > first) visit(b - 1, b - 1 == first, false, false);
  }
  if ((end - 1) % 2 == 1 && !hands_over) visit(end - 1, end - 1 == first, false, false);  // the last block of all
  // The drift entry: this run's first block is even and the previous thread's last is odd.
  if (first > 0 && first % 2 == 0) {
    order.push_back({static_cast<std::uint32_t>(first), true, false, false, false, true, false});
  }
}

}  // namespace pileflow::dem

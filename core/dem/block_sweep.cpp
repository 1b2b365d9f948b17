#include "core/dem/block_sweep.h"

namespace pileflow::dem {

void block_sweep(std::size_t first, std::size_t end, std::size_t blocks, std::vector<BlockVisit>& order) {
  order.clear();
  if (first >= end) return;
  const auto visit = [&](std::size_t b, bool wait_before, bool wait_after, bool signal) {
    order.push_back({static_cast<std::uint32_t>(b), wait_before, wait_after, signal});
  };
  // The even ends that the neighbours wait for, first.
  const bool last_signals = end < blocks && (end - 1) % 2 == 0;
  // (A run of one even block between two threads signals once, for both.)
  const bool first_signals = first > 0 && first % 2 == 0 && !(last_signals && first == end - 1);
  if (last_signals) visit(end - 1, false, false, true);
  if (first_signals) visit(first, false, false, true);
  // Then in increasing order, each odd block right after its later even neighbour.
  for (std::size_t b = first + first % 2; b < end; b += 2) {
    if (!(last_signals && b == end - 1) && !(first_signals && b == first)) visit(b, false, false, false);
    if (b > first) visit(b - 1, b - 1 == first, false, false);
  }
  if ((end - 1) % 2 == 1) visit(end - 1, end - 1 == first, end < blocks, false);
}

}  // namespace pileflow::dem

#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pileflow::dem {

// The order in which one thread visits its run [first, end) of the `blocks` blocks of the
// force stage (World::compute_forces_in). Block b's pairs add to the grains of blocks b and
// b + 1, and every grain must get the even block's contributions before the odd one's, so
// an odd block is visited only after both even neighbours. The even blocks at the ends of
// the run that a neighbouring thread waits for are visited first and signal it; an odd
// block whose even neighbour belongs to another thread waits for that block's signal.
struct BlockVisit {
  std::uint32_t block = 0;
  bool wait_before = false;  // wait for block - 1's signal (the previous thread's)
  bool wait_after = false;   // wait for block + 1's signal (the next thread's)
  bool signal = false;       // signal once done
};
void block_sweep(std::size_t first, std::size_t end, std::size_t blocks, std::vector<BlockVisit>& order);

}  // namespace pileflow::dem

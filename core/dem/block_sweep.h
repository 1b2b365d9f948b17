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
//
// With the next step's first half done in the same stage (drift ahead), a block's grains
// are drifted once both blocks whose pairs reach them are done: after block 0, after each
// odd block its own and the next block's grains. Where that next block is another thread's
// (an odd block last in its run), the other thread drifts them, in its own cache: the odd
// block is visited early (right after its even neighbour, once the neighbour thread's
// signal is there) and signals, and the other thread's last entry waits for that signal
// and drifts its first block (no pairs). Signals come in two tiers, so that no two
// threads wait for each other: an even block signals before its thread waits for
// anything; an odd block signals after waiting only for even blocks' signals; the drift
// entry waits for an odd block's signal, last.
struct BlockVisit {
  std::uint32_t block = 0;
  bool wait_before = false;  // wait for block - 1's signal (the previous thread's)
  bool wait_after = false;   // wait for block + 1's signal (the next thread's)
  bool signal = false;       // signal once this block's pairs are done
  bool pairs = true;         // false: the drift entry (wait_before, then drift this block)
  // With drift ahead, afterwards: drift this block's grains, and the next block's.
  bool drift = false;
  bool drift_next = false;
};
void block_sweep(std::size_t first, std::size_t end, std::size_t blocks, std::vector<BlockVisit>& order);

}  // namespace pileflow::dem

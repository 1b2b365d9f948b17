#pragma once
// LAMMPS (and LIGGGHTS) text dumps in: `dump atom` / `dump custom` files made of
// `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS ...` and
// `ITEM: ATOMS <columns>` blocks, one block set per frame, plain or gzip-compressed.
// Values are in the dump's own units; nothing is converted here.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace pileflow::interop {

// A file that is not a dump, or a dump that breaks its own header: the message names the
// file, the line and what was expected there.
class DumpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct DumpFrame {
  std::uint64_t step = 0;
  double box_lo[3] = {0.0, 0.0, 0.0};
  double box_hi[3] = {0.0, 0.0, 0.0};
  std::vector<std::uint64_t> id;
  std::vector<int> type;                  // empty when the dump has no `type` column
  std::vector<double> x, y, z;            // unscaled positions (scaled xs ys zs are unscaled here)
  std::vector<double> diameter;           // empty when the dump has neither diameter nor radius
  std::vector<double> vx, vy, vz;         // empty when the dump has no velocities
  std::vector<double> omegax, omegay, omegaz;  // empty when the dump has no angular velocities
  bool has_time = false;                  // the frame had an ITEM: TIME
  double time = 0.0;                      // its value, in the dump's time unit
  std::size_t size() const { return id.size(); }
  bool has_velocity() const { return !vx.empty(); }
  bool has_spin() const { return !omegax.empty(); }
};

// Reads every frame (zlib reads plain and gzip files alike). Requires an `id` column and
// positions as x y z, xu yu zu or scaled xs ys zs (also xsu ysu zsu); `diameter` or
// `radius`, `type`, `vx vy vz` and `omegax omegay omegaz` are optional, other columns are
// ignored; an ITEM: TIME is kept. Throws
// DumpError for a file that is not a dump, a frame whose atom lines disagree with its
// NUMBER OF ATOMS, missing columns, a non-number, or time steps that do not increase.
std::vector<DumpFrame> read_lammps_dump(const std::string& path);

}  // namespace pileflow::interop

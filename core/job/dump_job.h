#pragma once
// A LAMMPS or LIGGGHTS run on disk through our analysis: the dump's grains become grain
// frames in laboratory units, profiled and analysed exactly as the grains of our own DEM
// jobs (the same profile grid, surface profile, repose slope, measurements, velocity
// profiles and fits), with the same output files and summary as `pileflow run`.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/analysis/frame.h"
#include "core/interop/lammps_dump.h"
#include "core/job/run.h"

namespace pileflow::job {

struct DumpSetup {
  int dimension = 3;             // 2: the run lies in the plane of x and the up axis
  char up = 'z';                 // the axis against gravity: 'y' or 'z'
  double length_mm = 1.0;        // one dump length unit in mm
  double time_s = 1.0;           // one dump time unit in s
  double timestep = 0.0;         // the run's time step in dump time units
  double disk_radius_mm = 0.0;
  double amplitude_mm = 0.0;
  double frequency_hz = 0.0;
  double grain_diameter_mm = std::numeric_limits<double>::quiet_NaN();  // NaN: the largest in the dump
  double repose_slope = std::numeric_limits<double>::quiet_NaN();       // NaN: measured on the first frame
  std::uint64_t start_step = 0;  // frames from this step on are t = 0 ...
  std::vector<int> exclude_types;  // atom types left out (e.g. floor grains)
  // Analysis settings (as the JobSpec fields of the same names).
  std::vector<double> radii_mm;  // empty: 0.25, 0.5, 0.75 R
  double flux_window_s = 0.1;
  double slope_half_window_mm = 5.0;
  double column_width_mm = 1.0;
  std::uint32_t velocity_periods = 20;
};

// Grains of one dump frame in laboratory units with the floor top at z = 0 and the disk
// centre on the axis (as the dump has them), and their velocities in mm/s when it has them.
struct DumpGrains {
  analysis::GrainFrame frame;
  std::vector<double> vx, vy, vz;
};

// Frames in laboratory units (t = (step - start_step) timestep time_s), all of them,
// excluded types left out. Throws std::invalid_argument for a bad setup (naming the
// option) and for grains without a diameter when grain_diameter_mm is not given.
std::vector<DumpGrains> dump_grains(const std::vector<interop::DumpFrame>& frames, const DumpSetup& setup);

// The whole analysis of a dump: the files and summary of fill_outputs, the summary with
// "source": "lammps-dump". Velocity profiles at each t_n: from displacements when the dump
// has frames at t_n and t_n + velocity_periods / f (within half a frame interval), else
// from the dump's own velocities at t_n when it has them, else none.
Output analyze_dump(const std::vector<interop::DumpFrame>& frames, const DumpSetup& setup);

}  // namespace pileflow::job

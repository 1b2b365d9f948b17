#pragma once
// Grain snapshots: every grain of a DEM job at one instant (position, velocity, spin,
// diameter, id, floor flag) in laboratory units, and the files other tools read them from:
// LAMMPS dump text (OVITO, LAMMPS read_dump) and VTK XML PolyData with a .pvd time series
// (ParaView). Numbers are written with 17 significant digits, so reading a file back gives
// the same doubles.
#include <cstdint>
#include <string>
#include <vector>

#include "core/interop/lammps_dump.h"

namespace pileflow::interop {

struct GrainSnapshot {
  std::uint32_t index = 0;  // k of t = k * snapshot_every_s
  std::uint64_t step = 0;   // the job's time step count
  double t_s = 0.0;         // time after the end of the ramp, s (the profiles' time axis)
  std::vector<std::uint64_t> id;
  std::vector<std::uint8_t> floor;   // 1: a grain of the vibrated floor, 0: a free grain
  std::vector<double> x, y, z;       // centre, mm (z up; 2D jobs lie in the x-z plane, y = 0)
  std::vector<double> vx, vy, vz;    // mm/s
  std::vector<double> wx, wy, wz;    // angular velocity, rad/s
  std::vector<double> diameter;      // mm
  std::size_t size() const { return id.size(); }
};

// "snapshot-000012" for index 12; the files add .dump, .dump.gz or .vtp.
std::string snapshot_stem(std::uint32_t index);

// One frame of LAMMPS dump text: ITEM: TIMESTEP (the step), ITEM: TIME (t_s), the grains'
// bounding box, and ATOMS id type x y z vx vy vz omegax omegay omegaz diameter, type 1 the
// free grains and 2 the floor. Units: mm, s.
std::string snapshot_dump(const GrainSnapshot& snapshot);

// Back from a frame that snapshot_dump wrote (read by read_lammps_dump); `index` is not in
// the dump. Throws DumpError when a column is missing.
GrainSnapshot snapshot_from_dump(const DumpFrame& frame, std::uint32_t index);

// VTK XML PolyData (ASCII): the centres as points with one vertex each, point data id,
// floor, diameter, radius, velocity and spin; field data TimeValue (t_s) and step.
std::string snapshot_vtp(const GrainSnapshot& snapshot);

struct PvdEntry {
  double t_s = 0.0;
  std::string file;  // relative to the .pvd
};
// A ParaView time series over the .vtp files.
std::string snapshot_pvd(const std::vector<PvdEntry>& entries);

}  // namespace pileflow::interop

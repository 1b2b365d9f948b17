#pragma once
// What the analysis reads: grain frames and profile series, in laboratory units (mm, s),
// with the floor top at z = 0 and the disk centre at x = y = 0. Analysis never changes
// the simulation state (SPEC §7; STYLE.md "analysis is read-only").
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pileflow::analysis {

enum class Geometry { planar, axisymmetric };  // 2D folded on |x|; 3D on r

// Free grains at one instant.
struct GrainFrame {
  double t_s = 0.0;
  std::vector<std::uint64_t> id;  // stable grain ids (match grains between frames)
  std::vector<double> x, y, z;    // centres, mm
  std::vector<double> d;          // diameters, mm
};

// A uniform radial grid: position i is r_i = r0_mm + i * pitch_mm.
struct ProfileGrid {
  Geometry geometry = Geometry::planar;
  double r0_mm = 0.0;
  double pitch_mm = 0.5;
  std::size_t size = 0;
  // A wall on the axis (a periodic sector's post) of this radius: no material stands
  // inside it, so an empty bin there is a known zero, not a missing value (flux_at).
  double wall_radius_mm = 0.0;
  double r(std::size_t i) const { return r0_mm + static_cast<double>(i) * pitch_mm; }
};

// Heights h(r, t) in mm on one grid; NaN marks a missing value (a sensor dropout, an
// empty bin).
struct ProfileSeries {
  ProfileGrid grid;
  std::vector<double> t_s;
  std::vector<std::vector<double>> h_mm;  // h_mm[frame][i]
};

}  // namespace pileflow::analysis

#pragma once
// Scene building of SPEC §5-§6: the floor of fixed grains, and the random fill of a
// triangle (2D) or cone (3D) at packing fraction phi_init, relaxed to (almost) no overlap.
#include <cstddef>

#include "core/dem/rng.h"
#include "core/dem/world.h"

namespace pileflow::dem {

// Fixed grains of diameter 1 touching each other, tops at z = 0: a row along x (2D), or a
// hexagonal close-packed layer covering the disk of radius `radius` (3D). In a periodic
// sector (3D), a floor in the wedge 0 <= phi < sector_angle at r >= inner that the
// rotation repeats without a seam (docs/physics.md §12): the hexagonal layer's sites in the
// wedge where the layer maps onto itself (multiples of 60 degrees), else rings of sites
// 0.866 apart, each ring's sites evenly spaced in the angle, at most 1 apart.
std::size_t build_floor(World& world, double radius, double inner = 0.0);

struct FillSpec {
  double radius = 20.0;             // base radius R of the triangle/cone, core units
  double slope = 0.6;               // flank slope tan(theta) of the fill
  double packing_fraction = 0.75;   // phi_init
  double min_diameter = 0.70710678118654752;  // diameters uniform in [min_diameter, 1]
  double overlap_tolerance = 2e-3;  // relaxation ends when every overlap is below this (d)
  int max_iterations = 5000;
  // A periodic sector (3D): the fill is the cone's wedge 0 <= phi < sector_angle outside the
  // post (radius post_radius), each grain at least its radius from both faces, so that
  // none overlaps another through the faces.
  double sector_angle = 0.0;
  double post_radius = 0.0;
};

struct FillReport {
  std::size_t grains = 0;
  double packing_fraction = 0.0;  // achieved: grain volume / region volume
  double max_overlap = 0.0;       // after relaxation, core units
  int iterations = 0;
};

// Random placement inside the region followed by overlap relaxation (Jacobi projection
// of overlapping pairs apart, with the region's boundary as a constraint): unlike random
// sequential insertion this reaches phi_init, and it is deterministic for the Rng's seed
// whatever the thread count. Adds free grains to `world`.
FillReport fill_pile(World& world, const FillSpec& spec, Rng& rng);

}  // namespace pileflow::dem

#pragma once
// Shared set-ups and norms for the continuum-model tests.
#include <cmath>
#include <numbers>
#include <cstddef>
#include <vector>

#include "core/ndt/mesh.h"
#include "core/ndt/problem.h"
#include "core/ndt/profile_transfer.h"

namespace pileflow::ndt::testing {

// Alumina at the reference condition (SPEC §5: A = 0.04 mm, f = 200 Hz) with NDT
// parameters of the size the DEM fits give (c ~ 0.1, mu ~ repose slope 0.45).
inline Problem reference_cone(analysis::Geometry geometry, double slope_over_mu) {
  Problem p;
  p.geometry = geometry;
  p.law.c = 0.1;
  p.law.mu = 0.45;
  p.law.v_vib_mm_s = 0.04 * 2.0 * std::numbers::pi * 200.0;
  p.disk_radius_mm = 10.0;
  p.cells = 100;
  p.initial = Cone{slope_over_mu * p.law.mu, p.disk_radius_mm};
  p.duration_s = 1.0;
  p.sample_rate_hz = 50.0;
  return p;
}

// Volume-weighted L1 norm of a - b on the mesh, divided by the volume of b.
inline double relative_l1(const Mesh& mesh, const std::vector<double>& a,
                          const std::vector<double>& b) {
  double difference = 0.0;
  double reference = 0.0;
  for (std::size_t i = 0; i < mesh.cells; ++i) {
    difference += mesh.cell_measure(i) * std::abs(a[i] - b[i]);
    reference += mesh.cell_measure(i) * std::abs(b[i]);
  }
  return difference / reference;
}

// Reference cell heights averaged onto the cells of a coarser mesh.
inline std::vector<double> restricted(const Mesh& fine, const std::vector<double>& h_fine,
                                      const Mesh& coarse) {
  analysis::ProfileGrid grid{coarse.geometry, 0.5 * coarse.spacing_mm(), coarse.spacing_mm(),
                             coarse.cells};
  return bin_averages(fine, h_fine, grid);
}

inline double observed_order(double error_coarse, double error_fine, double refinement = 2.0) {
  return std::log(error_coarse / error_fine) / std::log(refinement);
}

}  // namespace pileflow::ndt::testing

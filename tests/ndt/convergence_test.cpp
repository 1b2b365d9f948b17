// Convergence under grid and step refinement against a fine reference solution of the
// same scheme (Richardson-style self-convergence): centred fluxes are second order in
// space, backward Euler first order in time.
#include <gtest/gtest.h>

#include <iostream>

#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

// The reference cone relaxed for 0.5 s, sampled at the end only.
Problem relaxing_cone(Geometry geometry, std::size_t cells, double time_step_s) {
  Problem p = testing::reference_cone(geometry, 0.8);
  p.cells = cells;
  p.duration_s = 0.5;
  p.sample_rate_hz = 2.0;
  p.max_time_step_s = time_step_s;
  return p;
}

std::vector<double> final_cells(const Problem& p) { return solve(p).cell_profiles.h_mm.back(); }

class Convergence : public ::testing::TestWithParam<Geometry> {};

TEST_P(Convergence, SecondOrderInSpace) {
  // The same (small) step everywhere, so the time error is common to all grids and cancels
  // against the reference.
  const double dt = 5e-3;
  const std::size_t reference_cells = 1600;
  const Problem fine = relaxing_cone(GetParam(), reference_cells, dt);
  const Mesh fine_mesh(fine.geometry, fine.disk_radius_mm, fine.cells);
  const std::vector<double> reference = final_cells(fine);
  std::vector<double> errors;
  for (std::size_t cells : {25, 50, 100, 200}) {
    const Problem p = relaxing_cone(GetParam(), cells, dt);
    const Mesh mesh(p.geometry, p.disk_radius_mm, p.cells);
    errors.push_back(testing::relative_l1(mesh, final_cells(p),
                                          testing::restricted(fine_mesh, reference, mesh)));
  }
  for (std::size_t k = 1; k < errors.size(); ++k) {
    const double order = testing::observed_order(errors[k - 1], errors[k]);
    std::cout << "space: L1 error " << errors[k] << ", observed order " << order << "\n";
  }
  EXPECT_GT(testing::observed_order(errors[2], errors[3]), 1.7);
}

TEST_P(Convergence, FirstOrderInTime) {
  const std::size_t cells = 100;
  const Mesh mesh(GetParam(), 10.0, cells);
  const std::vector<double> reference = final_cells(relaxing_cone(GetParam(), cells, 0.04 / 256));
  std::vector<double> errors;
  for (double dt : {0.04, 0.02, 0.01, 0.005}) {
    errors.push_back(testing::relative_l1(mesh, final_cells(relaxing_cone(GetParam(), cells, dt)),
                                          reference));
  }
  for (std::size_t k = 1; k < errors.size(); ++k) {
    const double order = testing::observed_order(errors[k - 1], errors[k]);
    std::cout << "time: L1 error " << errors[k] << ", observed order " << order << "\n";
  }
  const double order = testing::observed_order(errors[2], errors[3]);
  EXPECT_GT(order, 0.9);
  EXPECT_LT(order, 1.2);
}

INSTANTIATE_TEST_SUITE_P(BothGeometries, Convergence,
                         ::testing::Values(Geometry::planar, Geometry::axisymmetric));

}  // namespace
}  // namespace pileflow::ndt

// The linear-diffusion limit of the transport law. For s << mu, v_bar ~ K s with
// K = c v_vib / mu^2 (SPEC §8), so q = -K h grad h and
//     dh/dt = K div(h grad h) = (K/2) Laplacian(h^2):
// the porous-medium equation u_tau = Laplacian(u^m) with m = 2 in the time tau = K t / 2.
// Its Barenblatt (source-type) solution in n dimensions (G. I. Barenblatt 1952; see
// J. L. Vazquez, "The Porous Medium Equation", Oxford 2007, on the Barenblatt solutions) is
//     u = tau^-alpha (C - k |x|^2 tau^(-2 beta))_+^(1/(m-1)),
//     alpha = n / (n (m-1) + 2),  beta = alpha / n,  k = alpha (m-1) / (2 m n),
// i.e. alpha = beta = 1/3, k = 1/12 for the planar model (n = 1, both flanks folded) and
// alpha = 1/2, beta = 1/4, k = 1/16 for the axisymmetric one (n = 2). mu is taken so large
// that (s/mu)^2 < 1e-6 on the whole profile; the support stays inside the disk, so the
// edge plays no part. The step (1 ms) keeps the time error below the spatial error on
// these grids.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

struct Barenblatt {
  double alpha, beta, k;
  double constant = 1.0;  // C, in mm

  explicit Barenblatt(Geometry g)
      : alpha(g == Geometry::planar ? 1.0 / 3.0 : 0.5),
        beta(g == Geometry::planar ? 1.0 / 3.0 : 0.25),
        k(g == Geometry::planar ? 1.0 / 12.0 : 1.0 / 16.0) {}

  double height(double r, double tau) const {
    return std::pow(tau, -alpha) * std::max(0.0, constant - k * r * r * std::pow(tau, -2.0 * beta));
  }
  // Cell average with the geometry's measure, by a fine midpoint rule.
  double cell_average(const Mesh& mesh, std::size_t i, double tau) const {
    const int parts = 64;
    double sum = 0.0, measure = 0.0;
    for (int j = 0; j < parts; ++j) {
      const double r = mesh.face_r(i) + (j + 0.5) * mesh.spacing_mm() / parts;
      const double w = mesh.geometry == Geometry::planar ? 1.0 : r;
      sum += w * height(r, tau);
      measure += w;
    }
    return sum / measure;
  }
};

constexpr double kMobility = 1.0;  // K in mm/s
constexpr double kTau0 = 1.0;

Problem barenblatt_problem(Geometry g, std::size_t cells, double tau_end) {
  Problem p;
  p.geometry = g;
  p.law.mu = 1000.0;
  p.law.v_vib_mm_s = 1.0;
  p.law.c = kMobility * p.law.mu * p.law.mu / p.law.v_vib_mm_s;  // K = c v_vib / mu^2
  p.disk_radius_mm = 20.0;
  p.cells = cells;
  p.duration_s = 2.0 * (tau_end - kTau0) / kMobility;
  p.sample_rate_hz = 1.0 / p.duration_s;
  p.max_time_step_s = 1e-3;
  const Mesh mesh(g, p.disk_radius_mm, cells);
  const Barenblatt exact(g);
  SampledProfile start;
  start.grid = {g, 0.5 * mesh.spacing_mm(), mesh.spacing_mm(), cells};
  for (std::size_t i = 0; i < cells; ++i) start.h_mm.push_back(exact.cell_average(mesh, i, kTau0));
  p.initial = start;
  return p;
}

class PorousMediumLimit : public ::testing::TestWithParam<Geometry> {};

TEST_P(PorousMediumLimit, ConvergesToTheBarenblattSolution) {
  const Geometry g = GetParam();
  const double tau_end = g == Geometry::planar ? 4.0 : 8.0;
  const Barenblatt exact(g);
  std::vector<double> errors;
  for (std::size_t cells : {50, 100, 200}) {
    const Problem p = barenblatt_problem(g, cells, tau_end);
    const Mesh mesh(g, p.disk_radius_mm, cells);
    const Solution s = solve(p);
    std::vector<double> h_exact(cells);
    for (std::size_t i = 0; i < cells; ++i) h_exact[i] = exact.cell_average(mesh, i, tau_end);
    errors.push_back(testing::relative_l1(mesh, s.cell_profiles.h_mm.back(), h_exact));
    // No front reaches the edge: nothing flows out, volume is kept.
    EXPECT_LT(s.outflow_volume.back(), 1e-12 * s.volume.front());
    EXPECT_NEAR(s.volume.back(), s.volume.front(), 1e-12 * s.volume.front());
  }
  for (std::size_t k = 0; k < errors.size(); ++k) {
    std::cout << "Barenblatt L1 error " << errors[k];
    if (k > 0) std::cout << ", observed order " << testing::observed_order(errors[k - 1], errors[k]);
    std::cout << "\n";
  }
  for (std::size_t k = 1; k < errors.size(); ++k) EXPECT_LT(errors[k], errors[k - 1]);
  // The front of the Barenblatt profile is a corner, which costs some of the second
  // order: observed 1.75 (planar) and 1.5 (axisymmetric) over the fourfold refinement.
  EXPECT_GT(testing::observed_order(errors.front(), errors.back(), 4.0), 1.4);
  EXPECT_LT(errors.back(), 5e-4);
}

INSTANTIATE_TEST_SUITE_P(BothGeometries, PorousMediumLimit,
                         ::testing::Values(Geometry::planar, Geometry::axisymmetric));

}  // namespace
}  // namespace pileflow::ndt

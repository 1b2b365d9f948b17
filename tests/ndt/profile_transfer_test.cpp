// Initial profiles onto the cells, cells onto the DEM-like output bins (SPEC §7.1), and the
// problem built from a JobSpec.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/job/spec.h"
#include "core/ndt/from_spec.h"
#include "core/ndt/profile_transfer.h"
#include "core/ndt/solve.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

TEST(ProfileTransfer, OutputGridIsTheDemProfileGrid) {
  const Mesh mesh(Geometry::planar, 40.0, 400);
  const analysis::ProfileGrid grid = output_grid(mesh, 0.5);
  EXPECT_EQ(grid.size, 80u);
  EXPECT_DOUBLE_EQ(grid.r(0), 0.25);
  EXPECT_DOUBLE_EQ(grid.r(79), 39.75);
}

TEST(ProfileTransfer, BinAveragesKeepTheVolumeInBothGeometries) {
  for (Geometry g : {Geometry::planar, Geometry::axisymmetric}) {
    for (std::size_t cells : {400u, 333u}) {
      const Mesh mesh(g, 40.0, cells);
      const std::vector<double> h = cell_averages(mesh, Cone{0.45, 40.0});
      const analysis::ProfileGrid grid = output_grid(mesh, 0.5);
      const std::vector<double> bins = bin_averages(mesh, h, grid);
      const Mesh bin_mesh(g, 40.0, grid.size);
      EXPECT_NEAR(bin_mesh.volume(bins), mesh.volume(h), 1e-12 * mesh.volume(h)) << cells;
    }
  }
}

TEST(ProfileTransfer, ConeBinsAreExactConeAverages) {
  // Planar: the average of a linear function over a bin is its value at the bin centre.
  const Mesh mesh(Geometry::planar, 10.0, 200);
  const std::vector<double> h = cell_averages(mesh, Cone{0.4, 10.0});
  const analysis::ProfileGrid grid = output_grid(mesh, 0.5);
  const std::vector<double> bins = bin_averages(mesh, h, grid);
  for (std::size_t i = 0; i < grid.size; ++i) EXPECT_NEAR(bins[i], 0.4 * (10.0 - grid.r(i)), 1e-12);
}

TEST(ProfileTransfer, SampledProfileOnTheCellCentresIsTakenAsIs) {
  const Mesh mesh(Geometry::axisymmetric, 5.0, 10);
  SampledProfile p;
  p.grid = {Geometry::axisymmetric, 0.25, 0.5, 10};
  for (std::size_t i = 0; i < 10; ++i) p.h_mm.push_back(3.0 - 0.3 * static_cast<double>(i));
  p.h_mm[4] = std::nan("");  // a dropout, bridged linearly
  const std::vector<double> h = cell_values(mesh, p);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_NEAR(h[i], 3.0 - 0.3 * static_cast<double>(i), 1e-12);
}

TEST(ProfileTransfer, SampledProfileIsInterpolatedAndEndsAtTheEdge) {
  const Mesh mesh(Geometry::planar, 10.0, 100);
  SampledProfile p;
  p.grid = {Geometry::planar, 0.25, 0.5, 18};  // stops at 8.75 mm, short of the edge
  for (std::size_t i = 0; i < 18; ++i) p.h_mm.push_back(2.0 * (10.0 - p.grid.r(i)) / 10.0);
  const std::vector<double> h = cell_values(mesh, p);
  for (std::size_t i = 0; i < 100; ++i) {
    const double r = mesh.centre_r(i);
    const double expected = r < 0.25 ? 2.0 * 9.75 / 10.0 : 2.0 * (10.0 - r) / 10.0;
    EXPECT_NEAR(h[i], expected, 1e-12) << r;
  }
}

TEST(FromSpec, PaperPresetWithNdtModel) {
  proto::JobSpec spec = job::preset("paper-3d");
  job::set_field(spec, "model", "ndt");
  job::set_field(spec, "ndt_c", "0.12");
  job::set_field(spec, "ndt_mu", "0.5");
  job::validate(spec);
  const Problem p = problem_from_spec(spec);
  EXPECT_EQ(p.geometry, Geometry::axisymmetric);
  EXPECT_DOUBLE_EQ(p.law.c, 0.12);
  EXPECT_DOUBLE_EQ(p.law.mu, 0.5);
  EXPECT_NEAR(p.law.v_vib_mm_s, 0.04 * 2.0 * std::numbers::pi * 200.0, 1e-12);  // ~50.3 mm/s
  EXPECT_EQ(p.cells, spec.ndt_cells());
  EXPECT_DOUBLE_EQ(p.output_bin_mm, spec.grain_diameter_mm());
  const Cone cone = std::get<Cone>(p.initial);
  EXPECT_DOUBLE_EQ(cone.slope, spec.ndt_initial_slope());
  EXPECT_DOUBLE_EQ(cone.base_radius_mm, spec.disk_radius_mm());

  const Solution s = solve(p);
  EXPECT_EQ(s.profiles.t_s.size(), 251u);  // 5 s at 50 Hz, from t = 0
  EXPECT_DOUBLE_EQ(s.profiles.t_s.back(), 5.0);
  EXPECT_EQ(s.profiles.grid.size, 80u);
  EXPECT_EQ(s.profiles.h_mm.back().size(), 80u);
}

TEST(FromSpec, StoredProfileIsRequiredForJobInitial) {
  proto::JobSpec spec = job::preset("small-2d");
  job::set_field(spec, "model", "ndt");
  job::set_field(spec, "ndt_c", "0.1");
  job::set_field(spec, "ndt_mu", "0.45");
  job::set_field(spec, "ndt_initial", "job:7");
  EXPECT_THROW(problem_from_spec(spec), std::invalid_argument);
  SampledProfile settled{{Geometry::planar, 0.25, 0.5, 20}, std::vector<double>(20, 1.0)};
  const Problem p = problem_from_spec(spec, &settled);
  EXPECT_TRUE(std::holds_alternative<SampledProfile>(p.initial));
}

}  // namespace
}  // namespace pileflow::ndt

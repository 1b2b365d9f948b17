// Dump frames in laboratory units (core/job/dump_job.h): axes, units, time origin, type
// exclusion and the refusals of a bad setup, against values worked out by hand.
#include <cmath>

#include <gtest/gtest.h>

#include "core/job/dump_job.h"

namespace pileflow::job {
namespace {

interop::DumpFrame frame(std::uint64_t step) {
  interop::DumpFrame f;
  f.step = step;
  f.id = {1, 2};
  f.type = {1, 2};
  f.x = {-2.0, 3.0};
  f.y = {4.0, 0.0};   // the up axis of a LAMMPS 2D run
  f.z = {0.0, 0.0};
  f.diameter = {0.8, 1.0};
  f.vx = {1.0, 0.0};
  f.vy = {-2.0, 0.0};
  f.vz = {0.0, 0.0};
  return f;
}

DumpSetup setup_2d() {
  DumpSetup s;
  s.dimension = 2;
  s.up = 'y';
  s.length_mm = 0.5;     // core units: d = 0.5 mm
  s.time_s = 0.01;
  s.timestep = 0.001;
  s.disk_radius_mm = 10.0;
  s.amplitude_mm = 0.04;
  s.frequency_hz = 200.0;
  s.start_step = 1000;
  return s;
}

TEST(DumpGrains, TwoDimensionalRunWithUpAlongY) {
  const auto grains = dump_grains({frame(1000), frame(3000)}, setup_2d());
  ASSERT_EQ(grains.size(), 2u);
  // t = (step - start) * timestep * time unit: 0 and 2000 * 0.001 * 0.01 s = 0.02 s.
  EXPECT_DOUBLE_EQ(grains[0].frame.t_s, 0.0);
  EXPECT_DOUBLE_EQ(grains[1].frame.t_s, 0.02);
  const auto& f = grains[0].frame;
  ASSERT_EQ(f.id.size(), 2u);
  EXPECT_DOUBLE_EQ(f.x[0], -1.0);   // -2 * 0.5 mm
  EXPECT_DOUBLE_EQ(f.z[0], 2.0);    // up (y) 4 * 0.5 mm
  EXPECT_DOUBLE_EQ(f.y[0], 0.0);    // 2D: in the x-z plane
  EXPECT_DOUBLE_EQ(f.d[0], 0.4);
  // Velocities in mm/s: 0.5 mm / 0.01 s per unit.
  EXPECT_DOUBLE_EQ(grains[0].vx[0], 50.0);
  EXPECT_DOUBLE_EQ(grains[0].vz[0], -100.0);
}

TEST(DumpGrains, ExcludedTypesAndConstantDiameter) {
  DumpSetup s = setup_2d();
  s.exclude_types = {2};
  interop::DumpFrame f = frame(1000);
  f.diameter.clear();
  s.grain_diameter_mm = 0.5;
  const auto grains = dump_grains({f}, s);
  ASSERT_EQ(grains[0].frame.id.size(), 1u);
  EXPECT_EQ(grains[0].frame.id[0], 1u);
  EXPECT_DOUBLE_EQ(grains[0].frame.d[0], 0.5);
}

TEST(DumpGrains, ThreeDimensionalUpAlongYKeepsTheOtherAxisHorizontal) {
  DumpSetup s = setup_2d();
  s.dimension = 3;
  interop::DumpFrame f = frame(1000);
  f.z = {7.0, 1.0};
  const auto grains = dump_grains({f}, s);
  EXPECT_DOUBLE_EQ(grains[0].frame.y[0], 3.5);  // dump z is horizontal
  EXPECT_DOUBLE_EQ(grains[0].frame.z[0], 2.0);  // dump y is up
}

TEST(DumpGrains, RefusesABadSetupNamingTheOption) {
  DumpSetup s = setup_2d();
  s.timestep = 0.0;
  try {
    dump_grains({frame(0)}, s);
    FAIL() << "accepted --timestep 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("invalid --timestep = 0: allowed a finite number > 0"), std::string::npos)
        << e.what();
  }
  interop::DumpFrame f = frame(0);
  f.diameter.clear();
  try {
    dump_grains({f}, setup_2d());
    FAIL() << "accepted a dump without diameters and no --grain-diameter-mm";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("give --grain-diameter-mm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pileflow::job

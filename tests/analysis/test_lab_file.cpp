// The `# pileflow-profiles v1` reader: valid files, and clear errors for broken ones.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "core/analysis/flux.h"
#include "core/analysis/lab_file.h"
#include "core/analysis/writers.h"

namespace pileflow::analysis {
namespace {

const std::string header =
    "# pileflow-profiles v1\n"
    "# geometry: axisymmetric          (or planar)\n"
    "# pixel_pitch_mm: 0.050\n"
    "# frame_rate_hz: 50.0\n"
    "# amplitude_mm: 0.040\n"
    "# frequency_hz: 200.0\n"
    "# grain_diameter_mm: 0.5\n"
    "# repose_slope: 0.450             (fixes mu for the fit)\n"
    "# disk_radius_mm: 40.0\n";

LabProfiles read(const std::string& text) {
  std::istringstream in(text);
  return read_lab_profiles(in, "p.csv");
}

// The message of the LabFormatError that reading `text` throws.
std::string error_of(const std::string& text) {
  try {
    read(text);
  } catch (const LabFormatError& e) {
    return e.what();
  }
  return "no error";
}

TEST(LabFile, ReadsHeaderRowsAndDropouts) {
  const LabProfiles p = read(header + "t_s,h_0,h_1,h_2\n0.00,16.5,16.4,16.3\r\n0.02,16.5,,16.2\n");
  EXPECT_EQ(p.header.geometry, Geometry::axisymmetric);
  EXPECT_DOUBLE_EQ(p.header.pixel_pitch_mm, 0.05);
  EXPECT_DOUBLE_EQ(p.header.repose_slope, 0.45);
  EXPECT_DOUBLE_EQ(p.header.amplitude_mm, 0.04);
  ASSERT_EQ(p.series.t_s.size(), 2u);
  EXPECT_EQ(p.series.grid.size, 3u);
  EXPECT_DOUBLE_EQ(p.series.grid.r(2), 0.1);
  EXPECT_DOUBLE_EQ(p.series.h_mm[0][2], 16.3);
  EXPECT_TRUE(std::isnan(p.series.h_mm[1][1]));  // empty cell = sensor dropout
}

TEST(LabFile, WriterRoundTrips) {
  const LabProfiles p = read(header + "t_s,h_0,h_1\n0,1.25,\n0.02,1.5,2\n");
  const LabProfiles q = read(write_lab_profiles(p));
  EXPECT_EQ(q.series.h_mm[1][1], 2.0);
  EXPECT_TRUE(std::isnan(q.series.h_mm[0][1]));
  EXPECT_EQ(q.header.frequency_hz, 200.0);
}

// A sector job's profiles (its post's bins empty in every frame) read back from the file
// the job writes: the wall comes back with them, and with it the flux across the post
// (without it the empty bins are a 1.5 mm gap and q is NaN; test_slope_flux.cpp has the
// analytic value).
TEST(LabFile, ASectorsPostComesBackFromTheFileAndSoDoesItsFlux) {
  ProfileSeries series;
  series.grid = ProfileGrid{Geometry::axisymmetric, 0.25, 0.5, 30, 1.75};
  series.t_s = {0.0, 0.1};
  for (double drop : {0.0, 0.1}) {
    std::vector<double> h(series.grid.size);
    for (std::size_t i = 0; i < h.size(); ++i) h[i] = series.grid.r(i) < 1.75 ? std::nan("") : 10 - drop - 0.2 * series.grid.r(i);
    series.h_mm.push_back(h);
  }
  LabHeader h;
  h.pixel_pitch_mm = 0.5;
  h.frame_rate_hz = 10;
  h.amplitude_mm = 0.04;
  h.frequency_hz = 200;
  h.grain_diameter_mm = 0.5;
  h.repose_slope = 0.4;
  h.disk_radius_mm = 15;
  const std::string text = profiles_csv(series, h);
  EXPECT_NE(text.find("# wall_radius_mm: 1.75\n"), std::string::npos);
  const LabProfiles back = read(text);
  EXPECT_EQ(back.series.grid.wall_radius_mm, 1.75);
  const double q = flux_at(series.grid, series.h_mm[0], series.h_mm[1], 0.1, 10.0);
  ASSERT_TRUE(std::isfinite(q));
  EXPECT_EQ(flux_at(back.series.grid, back.series.h_mm[0], back.series.h_mm[1], 0.1, 10.0), q);
  // A whole disk writes no wall, and reads back none.
  series.grid.wall_radius_mm = 0;
  EXPECT_EQ(profiles_csv(series, h).find("wall_radius_mm"), std::string::npos);
  EXPECT_EQ(error_of(header + "# wall_radius_mm: -1\nt_s,h_0\n0,1\n"),
            "p.csv:10: header key 'wall_radius_mm' must be 0 or more (the radius of a wall on the axis), found -1");
}

TEST(LabFile, EmptyFile) {
  EXPECT_EQ(error_of(""), "p.csv:1: the file is empty; a profile file starts with '# pileflow-profiles v1'");
}

TEST(LabFile, WrongFirstLine) {
  EXPECT_NE(error_of("t_s,h_0\n0,1\n").find("p.csv:1: expected '# pileflow-profiles v1'"), std::string::npos);
}

TEST(LabFile, MissingHeaderKeyNamesTheKeyAndTheLine) {
  std::string text = header;
  text.erase(text.find("# frame_rate_hz: 50.0\n"), std::string("# frame_rate_hz: 50.0\n").size());
  // Line 9 is the column line once frame_rate_hz is gone.
  EXPECT_EQ(error_of(text + "t_s,h_0\n0,1\n"),
            "p.csv:9: the header lacks the key 'frame_rate_hz' (write '# frame_rate_hz: VALUE' before the column line)");
}

TEST(LabFile, BadHeaderValues) {
  std::string text = header;
  text.replace(text.find("0.450"), 5, "steep");
  EXPECT_NE(error_of(text + "t_s,h_0\n0,1\n").find("p.csv:8: header key 'repose_slope': 'steep' is not a number"),
            std::string::npos);
  text = header;
  text.replace(text.find("axisymmetric"), 12, "conical");
  EXPECT_NE(error_of(text + "t_s,h_0\n0,1\n").find("p.csv:2: header key 'geometry' must be"), std::string::npos);
}

TEST(LabFile, RaggedRowGivesItsLineAndCellCounts) {
  EXPECT_EQ(error_of(header + "t_s,h_0,h_1\n0,1,2\n0.02,1\n"), "p.csv:12: the row has 2 cells, the column line has 3");
}

TEST(LabFile, TextInANumberNamesLineColumnAndCell) {
  EXPECT_EQ(error_of(header + "t_s,h_0,h_1\n0,1,2\n0.02,1,abc\n"),
            "p.csv:12: column 3 (h_1): 'abc' is not a height in mm");
  EXPECT_EQ(error_of(header + "t_s,h_0\nzero,1\n"), "p.csv:11: column 1 (t_s): 'zero' is not a time in s");
  EXPECT_EQ(error_of(header + "t_s,h_0\n0,1.5mm\n"), "p.csv:11: column 2 (h_0): '1.5mm' is not a height in mm");
}

TEST(LabFile, HeaderWithoutRowsOrColumnLine) {
  EXPECT_EQ(error_of(header), "p.csv:9: no column line 't_s,h_0,h_1,...' after the header");
  EXPECT_EQ(error_of(header + "t_s,h_0\n"), "p.csv:10: the file has a header but no profile rows");
  EXPECT_NE(error_of(header + "t_s,h_1\n0,1\n").find("p.csv:10: column 2 must be 'h_0'"), std::string::npos);
}

TEST(LabFile, TimesMustIncrease) {
  EXPECT_EQ(error_of(header + "t_s,h_0\n0.02,1\n0.02,1\n"), "p.csv:12: t_s = 0.02 does not increase on the previous row");
}

}  // namespace
}  // namespace pileflow::analysis

#include "core/analysis/lab_file.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include "core/analysis/number_text.h"

namespace pileflow::analysis {
namespace {

constexpr const char* magic = "# pileflow-profiles v1";

const std::vector<std::string>& required_keys() {
  static const std::vector<std::string> keys{"geometry",     "pixel_pitch_mm",    "frame_rate_hz",
                                             "amplitude_mm", "frequency_hz",      "grain_diameter_mm",
                                             "repose_slope", "disk_radius_mm"};
  return keys;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

// Parses the whole cell as a number or returns false.
bool parse_number(const std::string& cell, double& value) {
  if (cell.empty()) return false;
  const char* begin = cell.data();
  if (*begin == '+') ++begin;
  const auto [end, error] = std::from_chars(begin, cell.data() + cell.size(), value);
  return error == std::errc() && end == cell.data() + cell.size();
}

}  // namespace

LabFormatError::LabFormatError(const std::string& source, std::size_t line, const std::string& problem)
    : std::runtime_error(source + ":" + std::to_string(line) + ": " + problem), line_(line) {}

LabProfiles read_lab_profiles(std::istream& in, const std::string& source) {
  std::string line;
  std::size_t number = 0;
  const auto fail = [&](std::size_t at, const std::string& problem) { throw LabFormatError(source, at, problem); };

  if (!std::getline(in, line)) fail(1, "the file is empty; a profile file starts with '" + std::string(magic) + "'");
  ++number;
  if (trim(line) != magic) fail(1, "expected '" + std::string(magic) + "' as the first line, found '" + trim(line) + "'");

  // Header: "# key: value", the value's first word counts, the rest is a comment.
  std::map<std::string, std::pair<std::string, std::size_t>> keys;
  while (std::getline(in, line)) {
    ++number;
    const std::string text = trim(line);
    if (text.empty()) continue;
    if (text[0] != '#') break;
    const auto colon = text.find(':');
    if (colon == std::string::npos) continue;  // a free comment line
    const std::string key = trim(text.substr(1, colon - 1));
    std::istringstream value_words(text.substr(colon + 1));
    std::string value;
    value_words >> value;
    keys[key] = {value, number};
  }
  const std::size_t columns_line = number;
  if (in.eof() && (trim(line).empty() || trim(line)[0] == '#')) {
    fail(number, "no column line 't_s,h_0,h_1,...' after the header");
  }
  for (const auto& key : required_keys()) {
    if (!keys.count(key)) fail(columns_line, "the header lacks the key '" + key + "' (write '# " + key + ": VALUE' before the column line)");
  }

  LabProfiles out;
  LabHeader& h = out.header;
  const auto number_key = [&](const std::string& key, double& target, bool positive) {
    const auto& [text, at] = keys.at(key);
    if (!parse_number(text, target) || !std::isfinite(target)) fail(at, "header key '" + key + "': '" + text + "' is not a number");
    if (positive && !(target > 0.0)) fail(at, "header key '" + key + "' must be positive, found " + text);
  };
  const auto& [geometry, geometry_line] = keys.at("geometry");
  if (geometry == "axisymmetric") h.geometry = Geometry::axisymmetric;
  else if (geometry == "planar") h.geometry = Geometry::planar;
  else fail(geometry_line, "header key 'geometry' must be 'axisymmetric' or 'planar', found '" + geometry + "'");
  number_key("pixel_pitch_mm", h.pixel_pitch_mm, true);
  number_key("frame_rate_hz", h.frame_rate_hz, true);
  number_key("amplitude_mm", h.amplitude_mm, true);
  number_key("frequency_hz", h.frequency_hz, true);
  number_key("grain_diameter_mm", h.grain_diameter_mm, true);
  number_key("repose_slope", h.repose_slope, true);
  number_key("disk_radius_mm", h.disk_radius_mm, true);
  if (keys.count("first_pixel_r_mm")) number_key("first_pixel_r_mm", h.first_pixel_r_mm, false);
  if (keys.count("flux_window_s")) number_key("flux_window_s", h.flux_window_s, true);
  if (keys.count("slope_half_window_mm")) number_key("slope_half_window_mm", h.slope_half_window_mm, true);
  if (keys.count("wall_radius_mm")) {
    number_key("wall_radius_mm", h.wall_radius_mm, false);
    if (h.wall_radius_mm < 0.0) {
      fail(keys.at("wall_radius_mm").second,
           "header key 'wall_radius_mm' must be 0 or more (the radius of a wall on the axis), found " +
               keys.at("wall_radius_mm").first);
    }
  }
  if (keys.count("analysis_r_mm")) {
    const auto& [text, at] = keys.at("analysis_r_mm");
    for (const auto& cell : split_cells(text)) {
      double r = 0;
      if (!parse_number(cell, r) || !(r > 0.0) || !std::isfinite(r)) {
        fail(at, "header key 'analysis_r_mm': '" + text + "' is not a comma-separated list of positive radii in mm");
      }
      h.analysis_r_mm.push_back(r);
    }
  }

  // Column line: t_s,h_0,...,h_{N-1}.
  const std::vector<std::string> names = split_cells(line);
  if (names.size() < 2 || names[0] != "t_s") fail(columns_line, "the column line must start with 't_s,h_0', found '" + trim(line).substr(0, 40) + "'");
  for (std::size_t i = 1; i < names.size(); ++i) {
    if (names[i] != "h_" + std::to_string(i - 1)) {
      fail(columns_line, "column " + std::to_string(i + 1) + " must be 'h_" + std::to_string(i - 1) + "', found '" + names[i] + "'");
    }
  }
  const std::size_t pixels = names.size() - 1;
  out.series.grid = ProfileGrid{h.geometry, h.first_pixel_r_mm, h.pixel_pitch_mm, pixels, h.wall_radius_mm};

  constexpr double dropout = std::numeric_limits<double>::quiet_NaN();
  while (std::getline(in, line)) {
    ++number;
    if (trim(line).empty()) continue;
    const std::vector<std::string> cells = split_cells(line);
    if (cells.size() != names.size()) {
      fail(number, "the row has " + std::to_string(cells.size()) + " cells, the column line has " + std::to_string(names.size()));
    }
    double t = 0.0;
    if (!parse_number(cells[0], t) || !std::isfinite(t)) fail(number, "column 1 (t_s): '" + cells[0] + "' is not a time in s");
    if (!out.series.t_s.empty() && !(t > out.series.t_s.back())) {
      fail(number, "t_s = " + cells[0] + " does not increase on the previous row");
    }
    std::vector<double> heights(pixels, dropout);
    for (std::size_t i = 0; i < pixels; ++i) {
      const std::string& cell = cells[i + 1];
      if (cell.empty()) continue;
      if (!parse_number(cell, heights[i]) || std::isinf(heights[i])) {
        fail(number, "column " + std::to_string(i + 2) + " (" + names[i + 1] + "): '" + cell + "' is not a height in mm");
      }
    }
    out.series.t_s.push_back(t);
    out.series.h_mm.push_back(std::move(heights));
  }
  if (out.series.t_s.empty()) fail(number, "the file has a header but no profile rows");
  return out;
}

std::string write_lab_profiles(const LabProfiles& profiles) {
  const LabHeader& h = profiles.header;
  std::string out = std::string(magic) + "\n";
  const auto key = [&](const char* name, const std::string& value) { out += std::string("# ") + name + ": " + value + "\n"; };
  switch (h.geometry) {
    case Geometry::axisymmetric: key("geometry", "axisymmetric"); break;
    case Geometry::planar: key("geometry", "planar"); break;
  }
  key("pixel_pitch_mm", number_text(h.pixel_pitch_mm));
  key("first_pixel_r_mm", number_text(h.first_pixel_r_mm));
  key("frame_rate_hz", number_text(h.frame_rate_hz));
  key("amplitude_mm", number_text(h.amplitude_mm));
  key("frequency_hz", number_text(h.frequency_hz));
  key("grain_diameter_mm", number_text(h.grain_diameter_mm));
  key("repose_slope", number_text(h.repose_slope));
  key("disk_radius_mm", number_text(h.disk_radius_mm));
  if (!h.analysis_r_mm.empty()) {
    std::string radii;
    for (double r : h.analysis_r_mm) {
      if (!radii.empty()) radii += ',';
      radii += number_text(r);
    }
    key("analysis_r_mm", radii);
  }
  if (h.flux_window_s > 0) key("flux_window_s", number_text(h.flux_window_s));
  if (h.slope_half_window_mm > 0) key("slope_half_window_mm", number_text(h.slope_half_window_mm));
  if (h.wall_radius_mm > 0) key("wall_radius_mm", number_text(h.wall_radius_mm));
  out += "t_s";
  for (std::size_t i = 0; i < profiles.series.grid.size; ++i) out += ",h_" + std::to_string(i);
  out += "\n";
  for (std::size_t f = 0; f < profiles.series.t_s.size(); ++f) {
    out += number_text(profiles.series.t_s[f]);
    for (double v : profiles.series.h_mm[f]) {
      out += ",";
      if (std::isfinite(v)) out += number_text(v);
    }
    out += "\n";
  }
  return out;
}

}  // namespace pileflow::analysis

#include "server/initial_profile.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pileflow::server {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

double number(const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  return text.empty() || *end != '\0' ? std::nan("") : value;
}

}  // namespace

std::optional<ndt::SampledProfile> initial_profile_for(Store& store, const proto::JobSpec& spec) {
  if (spec.model() != proto::MODEL_NDT || spec.ndt_initial().rfind("job:", 0) != 0) return std::nullopt;
  const std::string name = spec.ndt_initial();
  const std::int64_t source_id = std::strtoll(name.c_str() + 4, nullptr, 10);
  const auto source = store.job(source_id, false);
  if (!source || source->state() != "succeeded") {
    throw std::runtime_error("ndt_initial = " + name + ": job " + std::to_string(source_id) +
                             (source ? " is " + source->state() : std::string(" does not exist")) +
                             "; the initial profile comes from a succeeded DEM job");
  }
  const auto files = store.files(source_id);
  const auto csv = files.find("profiles.csv");
  if (csv == files.end()) throw std::runtime_error("ndt_initial = " + name + ": that job stored no profiles.csv");
  // Header t_s,h_<r0>,h_<r1>,...; the settled profile is the row with an empty t_s,
  // after a '#' comment. Without one, the first frame.
  std::stringstream in(csv->second);
  std::string line;
  std::vector<double> radii;
  std::vector<double> settled, first;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto cells = split(line);
    if (radii.empty()) {
      for (std::size_t i = 1; i < cells.size(); ++i) radii.push_back(number(cells[i].substr(2)));
      continue;
    }
    std::vector<double> h;
    for (std::size_t i = 1; i < cells.size(); ++i) h.push_back(number(cells[i]));
    if (std::isnan(number(cells[0])) && settled.empty()) settled = h;
    if (!std::isnan(number(cells[0])) && first.empty()) first = h;
  }
  ndt::SampledProfile profile;
  profile.h_mm = settled.empty() ? first : settled;
  if (radii.size() < 2 || profile.h_mm.size() != radii.size()) {
    throw std::runtime_error("ndt_initial = " + name + ": the stored profiles.csv of job " + std::to_string(source_id) +
                             " has no usable profile");
  }
  profile.grid.geometry = source->spec().dimension() == 3 ? analysis::Geometry::axisymmetric : analysis::Geometry::planar;
  profile.grid.r0_mm = radii[0];
  profile.grid.pitch_mm = radii[1] - radii[0];
  profile.grid.size = radii.size();
  return profile;
}

}  // namespace pileflow::server

#include "core/analysis/result_schema.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "core/analysis/number_text.h"
#include "core/util/csv.h"
#include "core/util/json_number.h"

namespace pileflow::analysis::schema {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

double cell_value(const std::string& cell) {
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  return cell.empty() || end == cell.c_str() ? nan : v;
}

// For each schema column, its index among `names`, or -1.
std::vector<int> column_sources(const std::vector<std::string>& names) {
  const auto& columns = measurement_columns();
  std::vector<int> source(columns.size(), -1);
  for (std::size_t c = 0; c < columns.size(); ++c) {
    for (std::size_t n = 0; n < names.size(); ++n) {
      if (names[n] == columns[c].name) source[c] = static_cast<int>(n);
    }
  }
  return source;
}

}  // namespace

const std::vector<MeasurementColumn>& measurement_columns() {
  static const std::vector<MeasurementColumn> columns = {
      {"t_s", "s", "time of the first of the two frames of the flux window", &MeasurementRow::t_s},
      {"r_mm", "mm", "analysis radius (distance from the axis, or from the centre line in 2D)", &MeasurementRow::r_mm},
      {"h_mm", "mm", "pile height at r, mean of the two frames", &MeasurementRow::h_mm},
      {"slope", "1", "local slope -dh/dr at r (least squares over the slope window)", &MeasurementRow::slope},
      {"q_mm2_s", "mm^2/s", "outward flux per unit width through r, from the height change inside r", &MeasurementRow::q_mm2_s},
      {"v_bar_mm_s", "mm/s", "depth-averaged outward velocity q / h", &MeasurementRow::v_bar_mm_s},
      {"v_t0_mm_s", "mm/s", "surface velocity of the fit v(z) = v_t0 exp(-z/h_s)", &MeasurementRow::v_t0_mm_s},
      {"h_s_mm", "mm", "depth of the flowing layer h_s of that fit", &MeasurementRow::h_s_mm},
      {"v_t0_err_mm_s", "mm/s", "standard error of v_t0", &MeasurementRow::v_t0_err_mm_s},
      {"slope_window_lowest_h_mm", "mm", "lowest height inside the slope window (thin pile there: the slope is refused)",
       &MeasurementRow::slope_window_lowest_h_mm},
  };
  return columns;
}

const std::vector<FitParameter>& fit_parameters() {
  static const std::vector<FitParameter> parameters = {
      {"ndt_bulk.c", "c", "NDT coefficient c of the bulk fit v_bar(slope) with c and mu both free"},
      {"ndt_bulk.mu", "mu", "friction coefficient mu of that same fit (c and mu free)"},
      {"ndt_bulk_mu_fixed.c", "c(mu=tan)", "c of the bulk fit with mu held at the repose slope (tan of the repose angle)"},
      {"ndt_surface.c0", "c0", "surface coefficient c0 of the fit to the surface velocity v_t0(slope)"},
      {"layer.a", "a", "a of the fluidised-layer fit h_s/h = a * slope"},
  };
  return parameters;
}

std::string fit_key(std::string_view fit, std::string_view parameter) {
  std::string key(fit);
  key += '.';
  key += parameter;
  return key;
}

const std::vector<JobScalar>& job_scalars() {
  static const std::vector<JobScalar> scalars = {
      {"repose_slope", "repose", "1", "slope of the settled pile before shaking (measured, not fitted)",
       [](const ScalarInputs& in) { return in.result.repose_slope(); }},
  };
  return scalars;
}

const JobScalar* find_job_scalar(std::string_view name) {
  for (const auto& scalar : job_scalars()) {
    if (scalar.name == name) return &scalar;
  }
  return nullptr;
}

proto::MeasurementTable to_table(const std::vector<MeasurementRow>& rows) {
  proto::MeasurementTable table;
  const auto& columns = measurement_columns();
  for (const auto& column : columns) table.add_columns(std::string(column.name));
  table.mutable_values()->Reserve(static_cast<int>(rows.size() * columns.size()));
  for (const auto& row : rows) {
    for (const auto& column : columns) table.add_values(row.*column.member);
  }
  return table;
}

std::vector<MeasurementRow> from_table(const proto::MeasurementTable& table) {
  std::vector<std::string> names(table.columns().begin(), table.columns().end());
  std::vector<MeasurementRow> rows;
  if (names.empty()) return rows;
  const auto source = column_sources(names);
  const auto& columns = measurement_columns();
  const std::size_t width = names.size();
  for (std::size_t start = 0; start + width <= static_cast<std::size_t>(table.values_size()); start += width) {
    MeasurementRow row;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (source[c] >= 0) row.*columns[c].member = table.values(static_cast<int>(start) + source[c]);
    }
    rows.push_back(row);
  }
  return rows;
}

std::string to_csv(const std::vector<MeasurementRow>& rows) {
  const auto& columns = measurement_columns();
  std::string out;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (c > 0) out += ',';
    out += columns[c].name;
  }
  out += '\n';
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) out += ',';
      out += number_text(row.*columns[c].member);
    }
    out += '\n';
  }
  return out;
}

std::vector<MeasurementRow> from_csv(const std::string& text) {
  std::stringstream in(text);
  std::string line;
  std::vector<MeasurementRow> rows;
  std::vector<int> source;
  bool header = true;
  const auto& columns = measurement_columns();
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto cells = util::split_csv_line(line);
    if (header) {
      source = column_sources(cells);
      header = false;
      continue;
    }
    MeasurementRow row;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      const int s = source[c];
      if (s >= 0 && static_cast<std::size_t>(s) < cells.size()) {
        row.*columns[c].member = cell_value(cells[static_cast<std::size_t>(s)]);
      }
    }
    rows.push_back(row);
  }
  return rows;
}

void fill_scalars(const ScalarInputs& inputs, proto::Result& result, const std::vector<JobScalar>& scalars) {
  auto& out = *result.mutable_scalars();
  for (const auto& scalar : scalars) out[std::string(scalar.name)] = scalar.value(inputs);
}

nlohmann::json scalars_json(const proto::Result& result) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [name, value] : result.scalars()) out[name] = util::number_or_null(value);
  return out;
}

}  // namespace pileflow::analysis::schema

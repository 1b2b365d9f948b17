#include "client/study_plots.h"

#include <algorithm>
#include <cstdlib>
#include <map>

#include "client/study_table.h"

namespace pileflow::client {
namespace {

double number_or_nan(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

bool is_number(const std::string& text) {
  char* end = nullptr;
  std::strtod(text.c_str(), &end);
  return !text.empty() && *end == '\0';
}

}  // namespace

std::string study_value_name(const std::string& value) {
  static const std::map<std::string, std::string> per_job = {
      {"ndt_bulk.c", "c"}, {"ndt_bulk_mu_fixed.c", "c"}, {"ndt_surface.c0", "c0"}, {"layer.a", "a"},
      {"ndt_bulk.mu", "mu_free"}};
  if (auto it = per_job.find(value); it != per_job.end()) return it->second;
  for (const auto& v : study_values()) {
    if (v.name == value) return value;
  }
  std::string allowed;
  for (const auto& v : study_values()) allowed += (allowed.empty() ? "" : ", ") + v.name;
  throw std::invalid_argument("--value " + value + ": with --mu, allowed " + allowed);
}

fs::path plot_study_value(const nlohmann::json& table, const std::string& value, const std::string& field,
                          const fs::path& out) {
  std::vector<std::string> others;
  for (const auto& f : table["by"]) {
    if (f.get<std::string>() != field) others.push_back(f.get<std::string>());
  }
  if (others.size() + 1 != table["by"].size()) {
    throw std::invalid_argument("--by " + field + ": not one of the table's --by fields");
  }
  bool numeric = true;
  std::vector<std::string> names;  // the x tics of a text field, in row order
  for (const auto& row : table["rows"]) {
    const std::string key = row["key"][field];
    numeric = numeric && is_number(key);
    if (std::find(names.begin(), names.end(), key) == names.end()) names.push_back(key);
  }
  // One series per combination of the other fields.
  std::map<std::string, std::vector<const nlohmann::json*>> series;
  std::vector<std::string> order;
  for (const auto& row : table["rows"]) {
    std::string title;
    for (const auto& f : others) title += (title.empty() ? "" : " ") + f + "=" + row["key"][f].get<std::string>();
    if (!series.count(title)) order.push_back(title);
    series[title].push_back(&row);
  }
  const std::string stem = "table_" + value + "_by_" + field;
  DataFile fit(out / (stem + "_fit.dat")), bootstrap(out / (stem + "_bootstrap.dat"));
  double x_min = 0, x_max = 0;
  bool first = true;
  for (const auto& title : order) {
    fit.next_block(title);
    bootstrap.next_block(title);
    for (const auto* row : series[title]) {
      const std::string key = (*row)["key"][field];
      const double x = numeric ? std::strtod(key.c_str(), nullptr)
                               : static_cast<double>(std::find(names.begin(), names.end(), key) - names.begin());
      const double y = number_or_nan((*row)[value]);
      if (!std::isfinite(y)) continue;
      x_min = first ? x : std::min(x_min, x), x_max = first ? x : std::max(x_max, x), first = false;
      fit.point({x, y, number_or_nan((*row)[value + "_err"])});
      bootstrap.point({x, y, number_or_nan((*row)[value + "_err_bootstrap"])});
    }
  }
  if (fit.points() == 0 && bootstrap.points() == 0) {
    throw std::runtime_error("no group of the table has a value for " + value + " (see the table's notes)");
  }
  fit.save();
  bootstrap.save();
  const double span = x_max > x_min ? x_max - x_min : std::max(std::fabs(x_max), 1.0);
  const double dx = 0.01 * span;  // the two error bars side by side
  const fs::path png = out / (stem + ".png");
  std::string script = "set terminal pngcairo noenhanced size 1000,640\nset grid\n"
                       "set offsets graph 0.08, graph 0.08, graph 0.1, graph 0.1\n";
  if (!numeric) {
    std::string tics;
    for (std::size_t i = 0; i < names.size(); ++i) tics += (i ? ", " : "") + client::quoted(names[i]) + " " + std::to_string(i);
    script += "set xtics (" + tics + ")\n";
  }
  script += header(png, value + " against " + field + " (mu " + table["mu_mode"].get<std::string>() +
                            "): left bar the fit's standard error, right bar the bootstrap over jobs",
                   field, value);
  std::vector<std::string> curves;
  auto add_series = [&](const DataFile& data, const std::string& shift, int point_type, const std::string& what) {
    const auto titles = data.titles();
    for (std::size_t i = 0; i < titles.size(); ++i) {
      const auto colour = std::find(order.begin(), order.end(), titles[i]) - order.begin() + 1;
      curves.push_back(quoted(data.path().string()) + " index " + std::to_string(i) + " using ($1" + shift +
                       "):2:3 with yerrorbars lc " + std::to_string(colour) + " pt " + std::to_string(point_type) +
                       " title " + quoted((titles[i].empty() ? "" : titles[i] + ": ") + what));
    }
  };
  add_series(fit, "-" + number(dx), 7, "fit error");
  add_series(bootstrap, "+" + number(dx), 6, "bootstrap over jobs");
  const double mu = number_or_nan(table["mu"]);
  if (value == "mu_free" && std::isfinite(mu)) {
    const double mu_err = number_or_nan(table["mu_err"]);
    curves.push_back(number(mu) + " with lines lw 2 lc rgb 'black' title " +
                     quoted("mu used (" + table["mu_mode"].get<std::string>() + ") = " + label(mu)));
    if (std::isfinite(mu_err)) {
      curves.push_back(number(mu - mu_err) + " with lines dt 2 lc rgb 'black' title " + quoted("± its fit error"));
      curves.push_back(number(mu + mu_err) + " with lines dt 2 lc rgb 'black' notitle");
    }
  }
  script += "plot ";
  for (std::size_t i = 0; i < curves.size(); ++i) script += (i ? ", " : "") + curves[i];
  script += "\n";
  const fs::path script_path = out / (stem + ".gp");
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  return png;
}

}  // namespace pileflow::client

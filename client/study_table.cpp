#include "client/study_table.h"

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "client/cmd_common.h"

namespace pileflow::client {
namespace {

std::string number(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

std::string number_or_dash(const nlohmann::json& value, int digits) {
  return value.is_number() ? number(value.get<double>(), digits) : "-";
}

// The per-job fits' "mean ± sd [n]" of one value, as the plain table shows it.
std::string per_job_cell(const nlohmann::json& row, const std::string& key, int digits) {
  if (!row.contains("per_job") || !row["per_job"].contains(key)) return "-";
  const auto& v = row["per_job"][key];
  if (!v["mean"].is_number()) return "-";
  std::string text = number(v["mean"].get<double>(), digits);
  if (v["sd"].is_number()) text += " ± " + number(v["sd"].get<double>(), digits);
  return text + " [" + std::to_string(v["n"].get<std::size_t>()) + "]";
}

// Header and cells of the table, one line per row.
std::vector<std::vector<std::string>> cells_of(const nlohmann::json& table, int digits) {
  std::vector<std::vector<std::string>> lines;
  std::vector<std::string> header;
  for (const auto& field : table["by"]) header.push_back(field.get<std::string>());
  const bool row_mu = table["mu_mode"] == "repose";
  for (const char* title : {"n jobs", "n points"}) header.emplace_back(title);
  if (row_mu) header.emplace_back("mu (repose)");
  for (const auto& value : study_values()) header.push_back(value.title);
  header.emplace_back("corr(c,mu)");
  header.emplace_back("per-job c");
  lines.push_back(header);
  for (const auto& row : table["rows"]) {
    std::vector<std::string> line;
    for (const auto& field : table["by"]) line.push_back(row["key"][field.get<std::string>()].get<std::string>());
    line.push_back(std::to_string(row["n_jobs"].get<std::size_t>()));
    line.push_back(std::to_string(row["n_points"].get<std::size_t>()));
    if (row_mu) line.push_back(number_or_dash(row["mu"], digits));
    for (const auto& value : study_values()) line.push_back(study_cell(row, value.name, digits));
    line.push_back(number_or_dash(row["c_mu_correlation"], 3));
    line.push_back(per_job_cell(row, "ndt_bulk.c", digits));
    lines.push_back(line);
  }
  return lines;
}

std::vector<std::string> notes_of(const nlohmann::json& table) {
  std::vector<std::string> notes;
  if (table.contains("note") && !table["note"].get<std::string>().empty()) notes.push_back(table["note"].get<std::string>());
  for (const auto& row : table["rows"]) {
    const std::string note = row["note"];
    if (note.empty()) continue;
    std::string line;
    for (const auto& field : table["by"]) {
      const std::string name = field.get<std::string>();
      if (!line.empty()) line += ' ';
      line += name;
      line += '=';
      line += row["key"][name].get<std::string>();
    }
    if (line.empty()) line = "all";
    line += ": ";
    line += note;
    notes.push_back(line);
  }
  return notes;
}

}  // namespace

nlohmann::json fetch_study_table(Connection& connection, const StudyTableQuery& query) {
  proto::Request request;
  auto* table = request.mutable_table();
  for (const auto& field : query.by) table->add_by(field);
  table->set_preset(query.preset);
  table->set_mu(query.mu);
  if (query.reference_slope) table->set_reference_slope(*query.reference_slope);
  table->set_dimension(query.dimension);
  return nlohmann::json::parse(connection.call(request).table_json());
}

const std::vector<StudyValue>& study_values() {
  static const std::vector<StudyValue> values = {
      {"c", "c", "v_bar = c v_vib s/(mu² - s²) with the table's mu, all of the group's points"},
      {"c0", "c0", "the same law for the surface velocity v_t0, same mu"},
      {"a", "a", "h_s/h = a s"},
      {"v_bar_ref", "v_bar_ref (mm/s)", "the model's v_bar at the reference slope"},
      {"mu_free", "mu_free", "the group's own free fit of c and mu"},
  };
  return values;
}

std::string study_cell(const nlohmann::json& row, const std::string& name, int digits) {
  if (!row[name].is_number()) return "-";
  return number(row[name].get<double>(), digits) + " ± " + number_or_dash(row[name + "_err"], 2) + " ± " +
         number_or_dash(row[name + "_err_bootstrap"], 2);
}

std::string study_mu_line(const nlohmann::json& table, int digits) {
  const std::string mode = table["mu_mode"];
  if (mode == "pooled") {
    return "mu = " + number_or_dash(table["mu"], digits) + " ± " + number_or_dash(table["mu_err"], 2) + " (fit) ± " +
           number_or_dash(table["mu_err_bootstrap"], 2) +
           " (bootstrap over jobs): one free fit over every group's points, shared by all groups";
  }
  if (mode == "repose") return "mu = each group's mean repose slope (column mu)";
  return "mu = " + number_or_dash(table["mu"], digits) + " (given, no error)";
}

std::string study_legend() {
  std::string text = "Columns:\n  n jobs     the group's succeeded jobs\n"
                     "  n points   v_bar points admitted to the group's fit of c\n";
  for (const auto& value : study_values()) {
    text += legend_line(value.title, value.meaning);
  }
  text +=
      "  corr(c,mu) correlation of c and mu in the group's free fit\n"
      "  per-job c  mean ± sd [n] of the jobs' own fits of c (the plain `pileflow table`)\n"
      "Cells: value ± the fit's standard error ± the sd over a bootstrap of the group's jobs\n"
      "(whole jobs resampled; - for a group of one job); - : no value (see the notes).\n";
  return text;
}

void print_study_table(const nlohmann::json& table) {
  std::cout << study_mu_line(table) << "\nreference slope for v_bar_ref: "
            << number(table["reference_slope"].get<double>(), 4) << "\n\n";
  print_aligned(cells_of(table, 4));
  const auto notes = notes_of(table);
  if (!notes.empty()) {
    std::cout << "Notes:\n";
    for (const auto& note : notes) std::cout << "  " << note << "\n";
  }
  std::cout << "\n" << study_legend();
}

std::string study_markdown(const nlohmann::json& table, int digits) {
  const auto lines = cells_of(table, digits);
  std::string text;
  for (std::size_t l = 0; l < lines.size(); ++l) {
    text += "|";
    for (const auto& cell : lines[l]) text += " " + cell + " |";
    text += "\n";
    if (l == 0) {
      text += "|";
      for (std::size_t i = 0; i < lines[0].size(); ++i) text += "---|";
      text += "\n";
    }
  }
  const auto notes = notes_of(table);
  if (!notes.empty()) {
    text += "\nNotes:\n\n";
    for (const auto& note : notes) text += "- " + note + "\n";
  }
  return text;
}

}  // namespace pileflow::client

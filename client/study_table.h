#pragma once
// The study table (`pileflow table --mu ...`) as the client asks for it and shows it: the
// terminal table, and the same numbers as a Markdown table for `pileflow report`.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "client/connection.h"

namespace pileflow::client {

struct StudyTableQuery {
  std::vector<std::string> by;
  std::string preset;
  std::string mu;                         // pooled, repose or a number
  std::optional<double> reference_slope;  // default: the daemon's (0.2)
  unsigned dimension = 0;                 // 0: all
};

nlohmann::json fetch_study_table(Connection& connection, const StudyTableQuery& query);

// The estimated values of a row, in table order: JSON name and column title.
struct StudyValue {
  std::string name, title, meaning;
};
const std::vector<StudyValue>& study_values();

// "0.0835 ± 0.0041 ± 0.0050": the value, its fit's standard error, the bootstrap over jobs
// ("-" for a missing one); "-" alone when the value is missing. %.*g with `digits`.
std::string study_cell(const nlohmann::json& row, const std::string& name, int digits = 4);
// "mu = 0.52 ± 0.01 (fit) ± 0.02 (bootstrap), shared by every group" and the like.
std::string study_mu_line(const nlohmann::json& table, int digits = 4);

void print_study_table(const nlohmann::json& table);
// The same rows as a Markdown table (cells with `digits` significant digits) and the notes.
std::string study_markdown(const nlohmann::json& table, int digits);
std::string study_legend();

}  // namespace pileflow::client

#pragma once
// What the daemon-facing commands share: the connection and --json options, the mapping
// of errors to stderr and exit codes, and the JSON and text forms of jobs and events.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/connection.h"
#include "pileflow.pb.h"

namespace pileflow::client {

// Exit statuses of every pileflow command, one table (README.md, "Exit statuses").
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;       // the work could not be done: I/O, gnuplot, no fit, daemon fault
inline constexpr int kExitBadInput = 2;     // bad command line, spec key or value, preset, file
inline constexpr int kExitJobFailed = 3;    // the job failed (blew up) or was cancelled
inline constexpr int kExitNotFound = 4;     // no job with that id
inline constexpr int kExitRefused = 5;      // not allowed: another owner's job, or not in that state
inline constexpr int kExitUnavailable = 6;  // no daemon answered, or it refused the connection or key

// The exit status for an error (the table above) and its one-line message on stderr,
// prefixed "pileflow COMMAND: ".
int exit_status_for(const std::exception& error);
int report_error(const std::string& command, const std::exception& error);

struct CommonOptions {
  ConnectionOptions connection;
  bool json = false;
  double timeout_s = std::chrono::duration<double>(protocol::kReplyTimeout).count();
  int attempts = protocol::kAttempts;

  ConnectionOptions resolved() const;
};

void add_common_options(CLI::App& command, CommonOptions& options);

// Runs a command body, turning exceptions into a message on stderr and an exit status.
void run_guarded(int& exit_code, const std::function<int()>& body, const std::string& command = "");

nlohmann::json fits_json(const proto::Result& result);

// What a stored fit says about itself (its json field): whether a value came out, why
// not, and its R². Stores without that detail count a fit as ok when its values are finite.
struct FitStatus {
  bool ok = false;
  std::string note;
  double r_squared = 0;
  bool poor() const { return ok && r_squared < 0; }  // explains less than a constant would
  // "" for a good fit, else "NOT FITTED: why" or "POOR FIT: R² = -0.09 < 0".
  std::string flag() const;
};
FitStatus fit_status(const proto::Fit& fit);

// The table's columns: key in the table JSON, title, what it is, and whether it is a fitted
// parameter (or a per-job scalar). From the result schema (core/analysis/result_schema.h).
struct TableColumn {
  std::string key, title, meaning;
  bool fitted = true;
};
const std::vector<TableColumn>& table_columns();
// The schema's columns and then any other value the table holds, under its own name.
std::vector<TableColumn> table_columns(const nlohmann::json& table);
// Printed width of a cell: UTF-8 code points (±, ²), not bytes.
std::size_t display_width(const std::string& s);
// Rows of cells to stdout, each column padded to its widest cell plus two spaces.
void print_aligned(const std::vector<std::vector<std::string>>& lines);
// "  TITLE      MEANING\n": a legend line, the title padded to 11 columns.
std::string legend_line(const std::string& title, const std::string& meaning);
// The table JSON with every value's mean, sd and n replaced by its with_poor_fits ones
// (fits with R² < 0 averaged in too) where include_poor_fits.
nlohmann::json table_with_choice(nlohmann::json table, bool include_poor_fits);
nlohmann::json job_json(const proto::JobInfo& job, bool with_spec);
nlohmann::json event_json(const proto::Event& event);
std::string event_line(const proto::Event& event);
std::string spec_json(const proto::JobSpec& spec);

// A spec from --preset and/or --spec FILE (JSON JobSpec), then the --set assignments.
// "preset: small-2d, demo-2d, ..." for --preset's help, from the list of presets.
std::string preset_help();

proto::JobSpec spec_from_options(const std::string& preset, const std::string& spec_file,
                                 const std::vector<std::string>& assignments);

// The text form of a run's JSON summary (pileflow run, pileflow analyze of a dump).
// The first two lines of a run's text output (grains, steps, rate, state hash), and those
// followed by the fitted values of the summary's "fits".
void print_run_header(const nlohmann::json& summary);
void print_run_summary(const nlohmann::json& summary);

proto::JobInfo show_job(Connection& connection, std::int64_t id);

// "a,b,,c" -> {"a", "b", "c"} (the --by lists).
std::vector<std::string> split_commas(const std::string& text);

}  // namespace pileflow::client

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

// Exit statuses of the daemon-facing commands.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;        // refused request, bad input
inline constexpr int kExitUnavailable = 2;  // no daemon answered
inline constexpr int kExitJobFailed = 3;    // wait/watch: the job ended failed or cancelled

struct CommonOptions {
  ConnectionOptions connection;
  bool json = false;
  double timeout_s = std::chrono::duration<double>(protocol::kReplyTimeout).count();
  int attempts = protocol::kAttempts;

  ConnectionOptions resolved() const;
};

void add_common_options(CLI::App& command, CommonOptions& options);

// Runs a command body, turning exceptions into a message on stderr and an exit status.
void run_guarded(int& exit_code, const std::function<int()>& body);

nlohmann::json fits_json(const proto::Result& result);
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
void print_run_summary(const nlohmann::json& summary);

proto::JobInfo show_job(Connection& connection, std::int64_t id);

}  // namespace pileflow::client

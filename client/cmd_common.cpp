#include "client/cmd_common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "client/spec_fields.h"
#include "core/analysis/lab_file.h"
#include "core/analysis/result_schema.h"
#include "core/dem/blowup.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "core/util/json_number.h"

namespace pileflow::client {

ConnectionOptions CommonOptions::resolved() const {
  ConnectionOptions options = connection;
  options.reply_timeout = std::chrono::duration<double>(timeout_s);
  options.attempts = attempts;
  return options;
}

void add_common_options(CLI::App& command, CommonOptions& options) {
  command.add_option("--endpoint", options.connection.endpoint,
                     "pileflowd endpoint (default: PILEFLOW_ENDPOINT, else " + std::string(protocol::kDefaultEndpoint) + ")");
  command.add_option("--key", options.connection.key, "your CURVE key pair PREFIX (default: PILEFLOW_KEY)");
  command.add_option("--server-key", options.connection.server_key,
                     "the server's public key file (default: PILEFLOW_SERVER_KEY)");
  command.add_option("--timeout", options.timeout_s, "seconds to wait for each reply (default: PILEFLOW_TIMEOUT, else this)")
      ->envname("PILEFLOW_TIMEOUT")
      ->capture_default_str();
  command.add_option("--retries", options.attempts, "tries before giving up")->capture_default_str();
  command.add_flag("--json", options.json, "print JSON");
}

int exit_status_for(const std::exception& error) {
  if (dynamic_cast<const DaemonUnavailable*>(&error) != nullptr) return kExitUnavailable;
  if (const auto* refused = dynamic_cast<const RequestRefused*>(&error)) {
    switch (refused->code()) {
      case proto::BAD_REQUEST:
      case proto::INVALID_SPEC:
        return kExitBadInput;
      case proto::NOT_FOUND:
        return kExitNotFound;
      case proto::PERMISSION_DENIED:
      case proto::CONFLICT:
        return kExitRefused;
      default:
        return kExitFailed;  // BAD_VERSION, INTERNAL
    }
  }
  if (dynamic_cast<const dem::BlowUp*>(&error) != nullptr) return kExitJobFailed;
  // SpecError is an invalid_argument; so are the client's own refusals of options.
  if (dynamic_cast<const std::invalid_argument*>(&error) != nullptr) return kExitBadInput;
  if (dynamic_cast<const analysis::LabFormatError*>(&error) != nullptr) return kExitBadInput;
  return kExitFailed;
}

int report_error(const std::string& command, const std::exception& error) {
  std::cerr << "pileflow" << (command.empty() ? "" : " " + command) << ": ";
  if (const auto* refused = dynamic_cast<const RequestRefused*>(&error)) {
    std::cerr << proto::ErrorCode_Name(refused->code()) << ": ";
  }
  std::cerr << error.what() << "\n";
  return exit_status_for(error);
}

void run_guarded(int& exit_code, const std::function<int()>& body, const std::string& command) {
  try {
    exit_code = body();
  } catch (const std::exception& e) {
    exit_code = report_error(command, e);
  }
}

std::string FitStatus::flag() const {
  if (!ok) return "NOT FITTED: " + (note.empty() ? std::string("no value came out") : note);
  if (poor()) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "POOR FIT: R² = %.3g < 0, it explains less than a constant", r_squared);
    return buffer;
  }
  return "";
}

FitStatus fit_status(const proto::Fit& fit) {
  FitStatus status;
  status.r_squared = fit.r_squared();
  bool finite = fit.parameters_size() > 0;
  for (const auto& p : fit.parameters()) finite = finite && std::isfinite(p.value());
  status.ok = finite;
  if (!fit.json().empty()) {
    const auto detail = nlohmann::json::parse(fit.json(), nullptr, false);
    if (detail.is_object()) {
      if (detail.contains("ok") && detail["ok"].is_boolean()) status.ok = detail["ok"].get<bool>() && finite;
      if (detail.contains("note") && detail["note"].is_string()) status.note = detail["note"].get<std::string>();
    }
  }
  if (!status.ok && status.note.empty() && !finite) status.note = "no finite value";
  return status;
}

nlohmann::json fits_json(const proto::Result& result) {
  // NaN is not JSON: such numbers are null.
  nlohmann::json fits = nlohmann::json::object();
  for (const auto& fit : result.fits()) {
    nlohmann::json parameters = nlohmann::json::object();
    for (const auto& p : fit.parameters()) {
      parameters[p.name()] = {{"value", util::number_or_null(p.value())}, {"std_error", util::number_or_null(p.std_error())}};
    }
    const FitStatus status = fit_status(fit);
    fits[fit.name()] = {{"parameters", parameters},
                        {"ok", status.ok},
                        {"note", status.note},
                        {"poor_fit", status.poor()},
                        {"points_used", fit.points_used()},
                        {"points_refused", fit.points_refused()},
                        {"chi2_per_dof", util::number_or_null(fit.chi2_per_dof())},
                        {"r_squared", util::number_or_null(fit.r_squared())}};
  }
  return fits;
}

const std::vector<TableColumn>& table_columns() {
  static const std::vector<TableColumn> columns = [] {
    std::vector<TableColumn> out;
    for (const auto& p : analysis::schema::fit_parameters()) out.push_back({std::string(p.key), std::string(p.title), std::string(p.meaning), true});
    for (const auto& s : analysis::schema::job_scalars()) out.push_back({std::string(s.name), std::string(s.title), std::string(s.meaning), false});
    return out;
  }();
  return columns;
}

std::vector<TableColumn> table_columns(const nlohmann::json& table) {
  std::vector<TableColumn> columns = table_columns();
  std::set<std::string> extra;
  for (const auto& row : table["rows"]) {
    for (const auto& item : row["values"].items()) {
      const std::string& key = item.key();
      const bool known = std::any_of(columns.begin(), columns.end(), [&](const TableColumn& c) { return c.key == key; });
      if (!known) extra.insert(key);
    }
  }
  // A value the schema of this build does not name (a newer worker's scalar, or a fit
  // parameter added since): shown under its own name.
  for (const auto& key : extra) {
    const bool fitted = key.find('.') != std::string::npos;
    columns.push_back({key, key, fitted ? "fitted parameter" : "per-job value", fitted});
  }
  return columns;
}

std::size_t display_width(const std::string& s) {
  std::size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80 ? 1 : 0;  // UTF-8: count code points (±, ²)
  return n;
}

void print_aligned(const std::vector<std::vector<std::string>>& lines) {
  std::vector<std::size_t> width;
  for (const auto& line : lines) {
    if (width.size() < line.size()) width.resize(line.size(), 0);
    for (std::size_t i = 0; i < line.size(); ++i) width[i] = std::max(width[i], display_width(line[i]));
  }
  for (const auto& line : lines) {
    for (std::size_t i = 0; i < line.size(); ++i) {
      std::cout << line[i] << std::string(width[i] - display_width(line[i]) + 2, ' ');
    }
    std::cout << "\n";
  }
}

std::string legend_line(const std::string& title, const std::string& meaning) {
  return "  " + title + std::string(11 - std::min<std::size_t>(10, display_width(title)), ' ') + meaning + "\n";
}

nlohmann::json table_with_choice(nlohmann::json table, bool include_poor_fits) {
  table["include_poor_fits"] = include_poor_fits;
  if (!include_poor_fits) return table;
  for (auto& row : table["rows"]) {
    for (auto& [key, value] : row["values"].items()) {
      if (!value.contains("with_poor_fits")) continue;
      for (const char* field : {"mean", "sd", "n"}) value[field] = value["with_poor_fits"][field];
      value["left_out"] = nlohmann::json::array();
    }
  }
  return table;
}

std::string spec_json(const proto::JobSpec& spec) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string text;
  (void)google::protobuf::util::MessageToJsonString(spec, &text, options);
  return text;
}

nlohmann::json job_json(const proto::JobInfo& job, bool with_spec) {
  nlohmann::json differs = nlohmann::json::object();
  for (const auto& [field, value] : spec_differences(job.spec())) differs[field] = value;
  nlohmann::json out = {{"id", job.id()},
                        {"state", job.state()},
                        {"owner", job.owner()},
                        {"preset", job.spec().preset()},
                        {"spec_hash", job.spec_hash()},
                        {"differs", differs},
                        {"progress", job.progress()},
                        {"stage", job.stage()},
                        {"error", job.error()},
                        {"attempts", job.attempts()},
                        {"submitted_unix", job.submitted_unix()},
                        {"started_unix", job.started_unix()},
                        {"finished_unix", job.finished_unix()}};
  if (job.has_result()) {
    const auto& r = job.result();
    out["state_hash"] = r.state_hash();
    out["repose_slope"] = r.repose_slope();
    out["grains_initial"] = r.grains_initial();
    out["grains_removed"] = r.grains_removed();
    out["simulated_s"] = r.simulated_s();
    out["wall_s"] = r.wall_s();
    out["fits"] = fits_json(r);
    out["scalars"] = analysis::schema::scalars_json(r);
    out["provenance"] = job::provenance_json(r.provenance());
    // Files the daemon keeps beside its store (snapshots, the settled pile for LAMMPS).
    const auto summary = nlohmann::json::parse(r.summary_json(), nullptr, false);
    if (summary.is_object() && summary.contains("job_files")) out["job_files"] = summary["job_files"];
  } else {
    out["state_hash"] = "";
    out["fits"] = nlohmann::json::object();
  }
  // Where a remote worker runs or ran it (docs/service.md, "Remote workers and Slurm").
  if (!job.slurm_job_id().empty()) out["slurm_job_id"] = job.slurm_job_id();
  if (!job.node().empty()) out["node"] = job.node();
  if (!job.worker().empty()) out["worker"] = job.worker();
  if (with_spec) out["spec"] = nlohmann::json::parse(spec_json(job.spec()));
  return out;
}

nlohmann::json event_json(const proto::Event& event) {
  return {{"id", event.id()},           {"job_id", event.job_id()}, {"wall_time_unix", event.wall_time_unix()},
          {"kind", event.kind()},       {"message", event.message()}, {"sim_time_s", event.sim_time_s()}};
}

std::string event_line(const proto::Event& event) {
  const auto seconds = static_cast<std::time_t>(event.wall_time_unix());
  std::tm local{};
  localtime_r(&seconds, &local);
  char when[32];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", &local);
  std::ostringstream line;
  line << when << "  ";
  if (event.job_id() > 0) line << "job " << event.job_id() << "  ";
  line << event.kind() << ": " << event.message();
  return line.str();
}

std::string preset_help() {
  std::string names;
  for (const auto& name : job::preset_names()) names += std::string(names.empty() ? "" : ", ") + name;
  return "preset: " + names;
}

proto::JobSpec spec_from_options(const std::string& preset, const std::string& spec_file,
                                 const std::vector<std::string>& assignments) {
  if (preset.empty() && spec_file.empty()) {
    std::string names;
    for (const auto& name : job::preset_names()) names += std::string(names.empty() ? "" : ", ") + name;
    throw std::invalid_argument("give --preset NAME (" + names + ") or --spec FILE");
  }
  proto::JobSpec spec = preset.empty() ? proto::JobSpec() : job::preset(preset);
  if (!spec_file.empty()) {
    std::ifstream in(spec_file);
    if (!in) throw std::invalid_argument("cannot read the spec file " + spec_file);
    std::stringstream text;
    text << in.rdbuf();
    proto::JobSpec from_file;
    const auto status = google::protobuf::util::JsonStringToMessage(text.str(), &from_file);
    if (!status.ok()) {
      throw std::invalid_argument(spec_file + " is not a JSON JobSpec: " + std::string(status.message()));
    }
    // Fields the file sets replace the preset's; the others keep the preset's values.
    if (from_file.analysis_r_mm_size() > 0) spec.clear_analysis_r_mm();
    spec.MergeFrom(from_file);
  }
  for (const auto& assignment : assignments) job::apply_assignment(spec, assignment);
  return spec;
}

proto::JobInfo show_job(Connection& connection, std::int64_t id) {
  proto::Request request;
  request.mutable_show()->set_id(id);
  const auto reply = connection.call(request);
  if (reply.jobs_size() != 1) throw std::runtime_error("pileflowd sent no job for show " + std::to_string(id));
  return reply.jobs(0);
}

void print_run_header(const nlohmann::json& s) {
  const std::string sector =
      s.contains("sector_deg") ? " (a periodic sector of " + s["sector_deg"].dump() + " degrees)" : "";
  std::printf("model %s, %dD%s: %s grains, %s removed, repose slope %s\n", s.value("model", "").c_str(),
              s.value("dimension", 0), sector.c_str(), s["grains_initial"].dump().c_str(),
              s["grains_removed"].dump().c_str(), s["repose_slope"].dump().c_str());
  std::printf("%s steps, %.3f s simulated in %.2f s wall (%.3g grain-steps/s), state %s\n",
              s["steps"].dump().c_str(), s.value("simulated_s", 0.0), s.value("wall_s", 0.0),
              s.value("grain_steps_per_s", 0.0), s.value("state_hash", "").c_str());
}

void print_run_summary(const nlohmann::json& s) {
  print_run_header(s);
  std::printf("%-10s %14s %14s\n", "parameter", "value", "std error");
  for (const char* name : {"c", "mu", "c0", "a"}) {
    const auto& f = s["fits"];
    auto show = [&](const std::string& key) {
      return f.contains(key) && f[key].is_number() ? f[key].get<double>() : std::nan("");
    };
    std::printf("%-10s %14.5g %14.5g\n", name, show(name), show(std::string(name) + "_err"));
  }
}

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

}  // namespace pileflow::client

#include "client/cmd_common.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "core/job/spec.h"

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
  command.add_option("--timeout", options.timeout_s, "seconds to wait for each reply")->capture_default_str();
  command.add_option("--retries", options.attempts, "tries before giving up")->capture_default_str();
  command.add_flag("--json", options.json, "print JSON");
}

void run_guarded(int& exit_code, const std::function<int()>& body) {
  try {
    exit_code = body();
  } catch (const DaemonUnavailable& e) {
    std::cerr << "pileflow: " << e.what() << "\n";
    exit_code = kExitUnavailable;
  } catch (const RequestRefused& e) {
    std::cerr << "pileflow: " << proto::ErrorCode_Name(e.code()) << ": " << e.what() << "\n";
    exit_code = kExitError;
  } catch (const std::exception& e) {
    std::cerr << "pileflow: " << e.what() << "\n";
    exit_code = kExitError;
  }
}

nlohmann::json fits_json(const proto::Result& result) {
  nlohmann::json fits = nlohmann::json::object();
  for (const auto& fit : result.fits()) {
    nlohmann::json parameters = nlohmann::json::object();
    for (const auto& p : fit.parameters()) parameters[p.name()] = {{"value", p.value()}, {"std_error", p.std_error()}};
    fits[fit.name()] = {{"parameters", parameters},
                        {"points_used", fit.points_used()},
                        {"points_refused", fit.points_refused()},
                        {"chi2_per_dof", fit.chi2_per_dof()},
                        {"r_squared", fit.r_squared()}};
  }
  return fits;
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
  nlohmann::json out = {{"id", job.id()},
                        {"state", job.state()},
                        {"owner", job.owner()},
                        {"preset", job.spec().preset()},
                        {"spec_hash", job.spec_hash()},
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
    // Files the daemon keeps beside its store (snapshots, the settled pile for LAMMPS).
    const auto summary = nlohmann::json::parse(r.summary_json(), nullptr, false);
    if (summary.is_object() && summary.contains("job_files")) out["job_files"] = summary["job_files"];
  } else {
    out["state_hash"] = "";
    out["fits"] = nlohmann::json::object();
  }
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

void print_run_summary(const nlohmann::json& s) {
  std::printf("model %s, %dD: %s grains, %s removed, repose slope %s\n", s.value("model", "").c_str(),
              s.value("dimension", 0), s["grains_initial"].dump().c_str(), s["grains_removed"].dump().c_str(),
              s["repose_slope"].dump().c_str());
  std::printf("%s steps, %.3f s simulated in %.2f s wall (%.3g grain-steps/s), state %s\n",
              s["steps"].dump().c_str(), s.value("simulated_s", 0.0), s.value("wall_s", 0.0),
              s.value("grain_steps_per_s", 0.0), s.value("state_hash", "").c_str());
  std::printf("%-10s %14s %14s\n", "parameter", "value", "std error");
  for (const char* name : {"c", "mu", "c0", "a"}) {
    const auto& f = s["fits"];
    auto show = [&](const std::string& key) {
      return f.contains(key) && f[key].is_number() ? f[key].get<double>() : std::nan("");
    };
    std::printf("%-10s %14.5g %14.5g\n", name, show(name), show(std::string(name) + "_err"));
  }
}

}  // namespace pileflow::client

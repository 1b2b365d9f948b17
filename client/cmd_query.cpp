// pileflow ping / ls / show / events / table: read what pileflowd knows.
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "client/cmd_common.h"
#include "client/command.h"
#include "client/study_table.h"
#include "client/spec_fields.h"
#include "core/job/spec.h"

namespace pileflow::client {
namespace {

std::string fixed(double value, int precision) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", precision, value);
  return buffer;
}

std::string general(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.4g", value);
  return buffer;
}

void register_ping(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<CommonOptions>();
  auto* command = app.add_subcommand("ping", "check that pileflowd answers, and who it thinks you are");
  add_common_options(*command, *options);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->resolved());
      proto::Request request;
      request.mutable_ping();
      const auto reply = connection.call(request);
      if (options->json) {
        std::cout << nlohmann::json{{"user", reply.user()}, {"message", reply.message()}}.dump() << "\n";
      } else {
        std::cout << connection.endpoint() << ": " << reply.message() << "; you are " << reply.user() << "\n";
      }
      return kExitOk;
    });
  });
}

struct ListOptions {
  CommonOptions common;
  std::string state, owner, preset;
  std::vector<std::string> where;
  std::uint32_t limit = 0;
  std::int64_t before = 0;
};

void register_ls(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ListOptions>();
  auto* command = app.add_subcommand("ls", "list jobs, newest first, with the spec fields that differ from the preset");
  command->add_option("--state", options->state, "queued, running, succeeded, failed or cancelled");
  command->add_option("--owner", options->owner, "only this owner's jobs");
  command->add_option("--preset", options->preset, "only jobs built from this preset");
  command->add_option("--where", options->where, "only jobs whose spec field has this value: key=value (repeatable)");
  command->add_option("--limit", options->limit, "jobs per page (default 50)");
  command->add_option("--before", options->before, "page on: jobs with ids below this");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      std::vector<std::pair<std::string, std::string>> where;
      for (const auto& condition : options->where) {
        const auto eq = condition.find('=');
        if (eq == std::string::npos || eq == 0) throw job::SpecError("--where", condition, "key=value");
        where.emplace_back(condition.substr(0, eq), condition.substr(eq + 1));
        spec_matches(proto::JobSpec(), where.back().first, where.back().second);  // refuse unknown keys early
      }
      Connection connection(options->common.resolved());
      const std::uint32_t page = options->limit > 0 ? options->limit : 50;
      std::vector<proto::JobInfo> jobs;
      // Without --where one page; with it, page on until a page's worth matches.
      for (std::int64_t before = options->before;;) {
        proto::Request request;
        auto* list = request.mutable_list();
        list->set_state(options->state);
        list->set_owner(options->owner);
        list->set_preset(options->preset);
        list->set_limit(page);
        list->set_before_id(before);
        const auto reply = connection.call(request);
        for (const auto& job : reply.jobs()) {
          bool keep = jobs.size() < page;
          for (const auto& [field, value] : where) keep = keep && spec_matches(job.spec(), field, value);
          if (keep) jobs.push_back(job);
          before = job.id();
        }
        if (where.empty() || jobs.size() >= page || reply.jobs_size() < static_cast<int>(page)) break;
      }
      if (options->common.json) {
        nlohmann::json out = nlohmann::json::array();
        for (const auto& job : jobs) out.push_back(job_json(job, false));
        std::cout << out.dump() << "\n";
        return kExitOk;
      }
      std::cout << std::left << std::setw(7) << "ID" << std::setw(11) << "STATE" << std::setw(12) << "OWNER"
                << std::setw(10) << "PRESET" << std::setw(10) << "PROGRESS" << "DIFFERS FROM PRESET / ERROR\n";
      for (const auto& job : jobs) {
        std::cout << std::left << std::setw(7) << job.id() << std::setw(11) << job.state() << std::setw(12)
                  << job.owner() << std::setw(10) << job.spec().preset() << std::setw(10)
                  << (fixed(100.0 * job.progress(), 0) + "%") << differences_text(job.spec())
                  << (job.error().empty() ? "" : "  error: " + job.error()) << "\n";
      }
      return kExitOk;
    });
  });
}

void print_job(const proto::JobInfo& job) {
  std::cout << "job " << job.id() << "  " << job.state() << "  owner " << job.owner() << "  preset "
            << job.spec().preset() << "  spec " << job.spec_hash() << "\n";
  std::cout << "  differs from the preset: " << differences_text(job.spec()) << "\n";
  std::cout << "  progress " << fixed(100.0 * job.progress(), 1) << "%" << (job.stage().empty() ? "" : " (" + job.stage() + ")")
            << ", attempts " << job.attempts() << "\n";
  if (!job.worker().empty() || !job.slurm_job_id().empty()) {
    std::cout << "  worker " << (job.worker().empty() ? "(not started yet)" : job.worker())
              << (job.node().empty() ? "" : " on node " + job.node())
              << (job.slurm_job_id().empty() ? "" : ", Slurm job " + job.slurm_job_id()) << "\n";
  }
  if (!job.error().empty()) std::cout << "  error: " << job.error() << "\n";
  if (!job.has_result()) return;
  const auto& r = job.result();
  std::cout << "  state_hash " << r.state_hash() << ", repose slope " << general(r.repose_slope()) << ", grains "
            << r.grains_initial() << " (" << r.grains_removed() << " removed), wall " << general(r.wall_s()) << " s\n";
  const auto& p = r.provenance();
  if (p.version().empty()) {
    std::cout << "  computed by a pileflow that did not record its build (physics version 0)\n";
  } else {
    std::cout << "  computed by pileflow " << p.version() << " (revision " << p.revision() << ", " << p.compiler()
              << ", " << p.build_type() << " " << p.flags() << "), physics version " << p.physics_version() << "\n";
  }
  for (const auto& fit : r.fits()) {
    const FitStatus status = fit_status(fit);
    std::cout << "  fit " << std::left << std::setw(18) << fit.name();
    if (!status.ok) {
      std::cout << " " << status.flag() << "  (" << fit.points_used() << " points used, " << fit.points_refused()
                << " refused)\n";
      continue;
    }
    for (const auto& p : fit.parameters()) {
      std::cout << " " << p.name() << " = " << general(p.value()) << " ± " << general(p.std_error());
    }
    std::cout << "  (" << fit.points_used() << " points, R² " << general(fit.r_squared()) << ")";
    if (status.poor()) std::cout << "  " << status.flag();
    std::cout << "\n";
  }
}

struct ShowOptions {
  CommonOptions common;
  std::int64_t id = 0;
};

void register_show(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ShowOptions>();
  auto* command = app.add_subcommand("show", "one job: state, progress, result and fits");
  command->add_option("id", options->id, "job id")->required();
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      const auto job = show_job(connection, options->id);
      if (options->common.json) {
        std::cout << job_json(job, true).dump() << "\n";
      } else {
        print_job(job);
      }
      return kExitOk;
    });
  });
}

struct EventsOptions {
  CommonOptions common;
  std::int64_t id = 0;
  std::int64_t after = 0;
  bool follow = false;
};

void register_events(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<EventsOptions>();
  auto* command = app.add_subcommand("events", "the event log of one job, or of all jobs");
  command->add_option("id", options->id, "job id (all jobs when left out)");
  command->add_option("--after", options->after, "only events with ids above this");
  command->add_flag("--follow", options->follow, "keep printing new events (until the job ends, if one is given)");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      std::int64_t after = options->after;
      nlohmann::json collected = nlohmann::json::array();
      bool finishing = false;
      for (;;) {
        proto::Request request;
        request.mutable_events()->set_job_id(options->id);
        request.mutable_events()->set_after_id(after);
        const auto reply = connection.call(request);
        for (const auto& event : reply.events()) {
          after = event.id();
          if (options->common.json && !options->follow) {
            collected.push_back(event_json(event));
          } else if (options->common.json) {
            std::cout << event_json(event).dump() << "\n" << std::flush;
          } else {
            std::cout << event_line(event) << "\n" << std::flush;
          }
        }
        if (reply.events_size() > 0) continue;  // there may be more pages
        if (!options->follow || finishing) break;
        // Once the job has ended, drain what was written before that and stop.
        if (options->id > 0 && protocol::is_terminal_state(show_job(connection, options->id).state())) {
          finishing = true;
          continue;
        }
        std::this_thread::sleep_for(protocol::kPollInterval);
      }
      if (options->common.json && !options->follow) std::cout << collected.dump() << "\n";
      return kExitOk;
    });
  });
}

struct TableOptions {
  CommonOptions common;
  std::string by, preset, mu;
  std::optional<double> reference_slope;
  unsigned dimension = 0;
  bool include_poor_fits = false;
};

// One table cell: "mean ± sd [n]" over several fits, "value ± err* [1]" for one (its own
// standard error), "[n/N]" where fewer than the group's N jobs gave a value, "-" for none.
std::string table_cell(const nlohmann::json& value, std::size_t jobs) {
  const std::size_t n = value["n"].get<std::size_t>();
  std::string count = n == jobs ? "[" + std::to_string(n) + "]" : "[" + std::to_string(n) + "/" + std::to_string(jobs) + "]";
  if (n == 0 || value["mean"].is_null()) return "- " + count;
  std::string text = general(value["mean"].get<double>());
  if (!value["sd"].is_null()) {
    text += " ± " + general(value["sd"].get<double>());
  } else if (value.contains("fit_error") && !value["fit_error"].is_null()) {
    text += " ± " + general(value["fit_error"].get<double>()) + "*";
  }
  return text + " " + count;
}

// Why each fit that is not in a mean is out: R² < 0 (from the table) or the fit's own
// note (from the job), at most kMaxNotes lines.
std::vector<std::string> left_out_notes(const nlohmann::json& table, Connection& connection) {
  constexpr std::size_t kMaxNotes = 20;
  std::vector<std::string> notes;
  std::size_t more = 0;
  std::map<std::int64_t, proto::JobInfo> jobs;
  auto fit_of = [&](std::int64_t id, const std::string& fit) -> std::string {
    auto it = jobs.find(id);
    if (it == jobs.end()) it = jobs.emplace(id, show_job(connection, id)).first;
    for (const auto& f : it->second.result().fits()) {
      if (f.name() == fit) return fit_status(f).flag();
    }
    return "NOT FITTED: the job stored no " + fit + " fit";
  };
  for (const auto& row : table["rows"]) {
    for (const auto& column : table_columns(table)) {
      if (!column.fitted) continue;
      // A value no job of the row has: every job's fit failed.
      const nlohmann::json none = {{"left_out", nlohmann::json::array()}, {"failed", row["jobs"]}};
      const auto& value = row["values"].contains(column.key) ? row["values"][column.key] : none;
      const std::string fit = column.key.substr(0, column.key.find('.'));
      for (const auto& entry : value["left_out"]) {
        if (notes.size() >= kMaxNotes) { ++more; continue; }
        char buffer[160];
        std::snprintf(buffer, sizeof buffer, "job %lld %s = %s: R² = %.3g < 0, left out of the mean",
                      static_cast<long long>(entry["job"].get<std::int64_t>()), column.title.c_str(),
                      general(entry["value"].get<double>()).c_str(), entry["r_squared"].get<double>());
        notes.emplace_back(buffer);
      }
      for (const auto& id : value["failed"]) {
        if (notes.size() >= kMaxNotes) { ++more; continue; }
        notes.push_back("job " + std::to_string(id.get<std::int64_t>()) + " " + column.title + ": " +
                        fit_of(id.get<std::int64_t>(), fit));
      }
    }
  }
  if (more > 0) notes.push_back("... and " + std::to_string(more) + " more (pileflow table --json lists them all)");
  return notes;
}

std::string table_legend() {
  std::string text = "Columns:\n  n          succeeded jobs in the row\n";
  for (const auto& column : table_columns()) {
    text += legend_line(column.title, column.meaning + " (" + column.key + ")");
  }
  text +=
      "Cells: mean ± sd [k] over the k fits averaged (replicates); value ± err* [1]: a single fit and its own\n"
      "standard error; [k/n]: only k of the row's n jobs are averaged, the others' fits failed or had R² < 0\n"
      "(R² < 0 fits are left out unless --include-poor-fits); - : no value.\n";
  return text;
}

void print_table(const nlohmann::json& table, const std::vector<std::string>& notes) {
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> header;
  for (const auto& field : table["by"]) header.push_back(field.get<std::string>());
  header.push_back("n");
  const auto columns = table_columns(table);
  for (const auto& column : columns) header.push_back(column.title);
  cells.push_back(header);
  for (const auto& row : table["rows"]) {
    std::vector<std::string> line;
    for (const auto& field : table["by"]) line.push_back(row["key"][field.get<std::string>()].get<std::string>());
    const std::size_t jobs = row["count"].get<std::size_t>();
    line.push_back(std::to_string(jobs));
    for (const auto& column : columns) {
      if (!row["values"].contains(column.key)) {
        line.push_back(column.fitted ? "- [0/" + std::to_string(jobs) + "]" : "-");
        continue;
      }
      line.push_back(table_cell(row["values"][column.key], jobs));
    }
    cells.push_back(line);
  }
  if (table["by"].empty() && !table["rows"].empty()) {
    std::cout << "all " << table["rows"][0]["count"].get<std::size_t>()
              << " succeeded jobs averaged in one row (--by FIELD[,FIELD] groups them, e.g. --by restitution)\n";
  }
  print_aligned(cells);
  if (table["rows"].empty()) {
    std::cout << "(no succeeded jobs yet)\n";
    return;
  }
  if (!notes.empty()) {
    std::cout << "Not in the means:\n";
    for (const auto& note : notes) std::cout << "  " << note << "\n";
  }
  std::cout << "\n" << table_legend();
}

void register_table(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<TableOptions>();
  auto* command = app.add_subcommand("table", "fitted parameters grouped by spec fields: mean ± sd over replicates");
  command->add_option("--by", options->by, "spec fields to group by, e.g. restitution,amplitude_mm "
                                           "(without it every succeeded job is averaged into one row)");
  command->add_option("--preset", options->preset, "only jobs built from this preset");
  command->add_flag("--include-poor-fits", options->include_poor_fits,
                    "average fits with R² < 0 too (left out by default)");
  command->add_option("--mu", options->mu,
                      "the study table: each group's points fitted together with mu = pooled (one free fit shared "
                      "by all groups), repose (the group's mean repose slope) or a number in (0, 2); each value "
                      "with its fit error and a bootstrap over the group's jobs");
  command->add_option("--reference-slope", options->reference_slope,
                      "with --mu: the slope at which v_bar_ref is reported (default 0.2)");
  command->add_option("--dimension", options->dimension, "only jobs of this dimension (2 or 3)");
  add_common_options(*command, options->common);
  command->footer(table_legend() + "With --mu:\n" + study_legend());
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      if (!options->mu.empty() || options->reference_slope) {
        if (options->mu.empty()) throw std::invalid_argument("--reference-slope needs --mu pooled|repose|VALUE");
        if (options->include_poor_fits) throw std::invalid_argument("--include-poor-fits is for the table without --mu");
        const auto table = fetch_study_table(
            connection, {split_commas(options->by), options->preset, options->mu, options->reference_slope,
                         options->dimension});
        if (options->common.json) {
          std::cout << table.dump() << "\n";
        } else {
          print_study_table(table);
        }
        return kExitOk;
      }
      proto::Request request;
      for (const auto& field : split_commas(options->by)) request.mutable_table()->add_by(field);
      request.mutable_table()->set_preset(options->preset);
      request.mutable_table()->set_dimension(options->dimension);
      const auto table = table_with_choice(nlohmann::json::parse(connection.call(request).table_json()),
                                           options->include_poor_fits);
      if (options->common.json) {
        std::cout << table.dump() << "\n";
      } else {
        print_table(table, left_out_notes(table, connection));
      }
      return kExitOk;
    });
  });
}

const RegisterCommand ping_command(register_ping);
const RegisterCommand ls_command(register_ls);
const RegisterCommand show_command(register_show);
const RegisterCommand events_command(register_events);
const RegisterCommand table_command(register_table);

}  // namespace
}  // namespace pileflow::client

// pileflow ping / ls / show / events / table: read what pileflowd knows.
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "client/cmd_common.h"
#include "client/command.h"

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
  std::uint32_t limit = 0;
  std::int64_t before = 0;
};

void register_ls(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ListOptions>();
  auto* command = app.add_subcommand("ls", "list jobs, newest first");
  command->add_option("--state", options->state, "queued, running, succeeded, failed or cancelled");
  command->add_option("--owner", options->owner, "only this owner's jobs");
  command->add_option("--preset", options->preset, "only jobs built from this preset");
  command->add_option("--limit", options->limit, "jobs per page (default 50)");
  command->add_option("--before", options->before, "page on: jobs with ids below this");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      proto::Request request;
      auto* list = request.mutable_list();
      list->set_state(options->state);
      list->set_owner(options->owner);
      list->set_preset(options->preset);
      list->set_limit(options->limit);
      list->set_before_id(options->before);
      const auto reply = connection.call(request);
      if (options->common.json) {
        nlohmann::json jobs = nlohmann::json::array();
        for (const auto& job : reply.jobs()) jobs.push_back(job_json(job, false));
        std::cout << jobs.dump() << "\n";
        return kExitOk;
      }
      std::cout << std::left << std::setw(7) << "ID" << std::setw(11) << "STATE" << std::setw(12) << "OWNER"
                << std::setw(10) << "PRESET" << std::setw(9) << "PROGRESS" << std::setw(18) << "SPEC" << "ERROR\n";
      for (const auto& job : reply.jobs()) {
        std::cout << std::left << std::setw(7) << job.id() << std::setw(11) << job.state() << std::setw(12)
                  << job.owner() << std::setw(10) << job.spec().preset() << std::setw(9)
                  << (fixed(100.0 * job.progress(), 0) + "%") << std::setw(18) << job.spec_hash() << job.error()
                  << "\n";
      }
      return kExitOk;
    });
  });
}

void print_job(const proto::JobInfo& job) {
  std::cout << "job " << job.id() << "  " << job.state() << "  owner " << job.owner() << "  preset "
            << job.spec().preset() << "  spec " << job.spec_hash() << "\n";
  std::cout << "  progress " << fixed(100.0 * job.progress(), 1) << "%" << (job.stage().empty() ? "" : " (" + job.stage() + ")")
            << ", attempts " << job.attempts() << "\n";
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
    std::cout << "  fit " << std::left << std::setw(18) << fit.name();
    for (const auto& p : fit.parameters()) {
      std::cout << " " << p.name() << " = " << general(p.value()) << " ± " << general(p.std_error());
    }
    std::cout << "  (" << fit.points_used() << " points, R² " << general(fit.r_squared()) << ")\n";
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
  std::string by, preset;
};

// The columns a person usually compares; the JSON form has every fitted value.
const std::vector<std::pair<std::string, std::string>> kTableColumns = {
    {"ndt_bulk.c", "c"},         {"ndt_bulk.mu", "mu"}, {"ndt_bulk_mu_fixed.c", "c(mu=tan)"},
    {"ndt_surface.c0", "c0"},    {"layer.a", "a"},      {"repose_slope", "repose"}};

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> items;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) items.push_back(item);
  }
  return items;
}

void print_table(const nlohmann::json& table) {
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> header;
  for (const auto& field : table["by"]) header.push_back(field.get<std::string>());
  header.push_back("n");
  for (const auto& [key, title] : kTableColumns) header.push_back(title);
  cells.push_back(header);
  for (const auto& row : table["rows"]) {
    std::vector<std::string> line;
    for (const auto& field : table["by"]) line.push_back(row["key"][field.get<std::string>()].get<std::string>());
    line.push_back(std::to_string(row["count"].get<int>()));
    for (const auto& [key, title] : kTableColumns) {
      if (!row["values"].contains(key)) {
        line.push_back("-");
        continue;
      }
      const auto& value = row["values"][key];
      std::string text = general(value["mean"].get<double>());
      if (!value["sd"].is_null()) text += " ± " + general(value["sd"].get<double>());
      line.push_back(text);
    }
    cells.push_back(line);
  }
  std::vector<std::size_t> width(header.size(), 0);
  auto display_width = [](const std::string& s) {
    std::size_t n = 0;
    for (unsigned char c : s) n += (c & 0xC0) != 0x80 ? 1 : 0;  // UTF-8: count code points (±)
    return n;
  };
  for (const auto& line : cells) {
    for (std::size_t i = 0; i < line.size(); ++i) width[i] = std::max(width[i], display_width(line[i]));
  }
  for (const auto& line : cells) {
    for (std::size_t i = 0; i < line.size(); ++i) {
      std::cout << line[i] << std::string(width[i] - display_width(line[i]) + 2, ' ');
    }
    std::cout << "\n";
  }
  if (table["rows"].empty()) std::cout << "(no succeeded jobs yet)\n";
}

void register_table(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<TableOptions>();
  auto* command = app.add_subcommand("table", "fitted parameters grouped by spec fields: mean ± sd over replicates");
  command->add_option("--by", options->by, "spec fields to group by, e.g. restitution,amplitude_mm");
  command->add_option("--preset", options->preset, "only jobs built from this preset");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      proto::Request request;
      for (const auto& field : split_commas(options->by)) request.mutable_table()->add_by(field);
      request.mutable_table()->set_preset(options->preset);
      const auto table = nlohmann::json::parse(connection.call(request).table_json());
      if (options->common.json) {
        std::cout << table.dump() << "\n";
      } else {
        print_table(table);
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

// pileflow submit / sweep: queue one job, or a grid of jobs with replicate seeds.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>

#include <google/protobuf/descriptor.h>

#include "client/cmd_common.h"
#include "client/command.h"
#include "core/job/spec.h"
#include "core/job/sweep.h"

namespace pileflow::client {
namespace {

struct SubmitOptions {
  CommonOptions common;
  std::string preset, spec_file, sweep_file;
  std::vector<std::string> sets;
  bool force = false;
  int replicates = 1;
};

void add_spec_options(CLI::App& command, SubmitOptions& options, const std::string& set_help) {
  command.add_option("--preset", options.preset, preset_help());
  command.add_option("--spec", options.spec_file, "JobSpec as JSON (field names of pileflow.proto)");
  command.add_option("--set", options.sets, set_help)->allow_extra_args(false);
  command.add_flag("--force", options.force, "run again even if an identical job exists");
  add_common_options(command, options.common);
}

proto::Reply send_specs(const CommonOptions& common, const std::vector<proto::JobSpec>& specs, bool force) {
  proto::Request request;
  for (const auto& spec : specs) *request.mutable_submit()->add_specs() = spec;
  request.mutable_submit()->set_force(force);
  // One id for every retry of this submit: a retry whose first reply was lost gets the first
  // answer back instead of queueing the jobs again.
  std::random_device entropy;
  char id[33];
  std::snprintf(id, sizeof id, "%08x%08x%08x%08x", entropy(), entropy(), entropy(), entropy());
  request.mutable_submit()->set_request_id(id);
  Connection connection(common.resolved());
  return connection.call(request);
}

// The Cartesian product of the --set grids, replicates innermost (seed, seed+1, ...); with
// --file, the file's blocks, each on top of the file's base with the --set values applied.
std::vector<proto::JobSpec> sweep_specs(const SubmitOptions& options) {
  job::SweepBlock from_sets;
  from_sets.replicates = options.replicates;
  const auto* descriptor = proto::JobSpec::descriptor();
  std::vector<std::string> fixed;  // --set values applied to a sweep file's base
  for (const auto& assignment : options.sets) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) throw job::SpecError("--set", assignment, "key=value");
    const std::string key = assignment.substr(0, eq), text = assignment.substr(eq + 1);
    const auto* field = descriptor->FindFieldByName(key);
    // A repeated field (a list such as analysis_r_mm) is one value, not a grid.
    from_sets.axes.emplace_back(key, field != nullptr && field->is_repeated() ? std::vector<std::string>{text}
                                                                             : job::grid_values(key, text));
    fixed.push_back(assignment);
  }
  if (options.replicates < 1) throw std::invalid_argument("--replicates must be at least 1");
  if (options.sweep_file.empty()) {
    return job::expand_sweep(spec_from_options(options.preset, options.spec_file, {}), {from_sets});
  }
  if (!options.preset.empty() || !options.spec_file.empty()) {
    throw std::invalid_argument("--file names its own preset: give either --file or --preset/--spec");
  }
  std::ifstream in(options.sweep_file);
  if (!in) throw std::invalid_argument("cannot read the sweep file " + options.sweep_file);
  std::stringstream text;
  text << in.rdbuf();
  auto sweep = job::parse_sweep_file(text.str(), options.sweep_file);
  for (const auto& assignment : fixed) job::apply_assignment(sweep.base, assignment);
  return job::expand_sweep(sweep.base, sweep.blocks);
}

void register_submit(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<SubmitOptions>();
  auto* command = app.add_subcommand("submit", "queue a job on pileflowd");
  add_spec_options(*command, *options, "override a spec field: key=value (repeatable; `pileflow presets NAME` lists every key, its value and unit)");
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      const auto spec = spec_from_options(options->preset, options->spec_file, options->sets);
      job::validate(spec);
      const auto reply = send_specs(options->common, {spec}, options->force);
      const bool existed = reply.existed_size() > 0 && reply.existed(0);
      const std::string note = reply.notes_size() > 0 ? reply.notes(0) : "";
      if (options->common.json) {
        nlohmann::json out = {{"id", reply.ids(0)}, {"existed", existed}};
        if (!note.empty()) out["note"] = note;
        std::cout << out.dump() << "\n";
      } else if (existed) {
        std::cout << "job " << reply.ids(0) << " already exists with an identical spec (--force runs it again)\n";
      } else {
        std::cout << "job " << reply.ids(0) << " queued" << (note.empty() ? "" : ": " + note) << "\n";
      }
      return kExitOk;
    });
  });
}

void register_sweep(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<SubmitOptions>();
  auto* command = app.add_subcommand("sweep", "queue a grid of jobs: --set key=a,b,c or key=lo:hi:step");
  add_spec_options(*command, *options, "a grid over a spec field: key=a,b,c or key=lo:hi:step (repeatable)");
  command->add_option("--replicates", options->replicates, "seeds per grid point (seed, seed+1, ...)")
      ->capture_default_str();
  command->add_option("--file", options->sweep_file,
                      "a sweep file (JSON: preset, set, grids; docs/service.md); --set values then fix fields of its base");
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      const auto specs = sweep_specs(*options);
      const auto reply = send_specs(options->common, specs, options->force);
      int existing = 0;
      for (bool existed : reply.existed()) existing += existed ? 1 : 0;
      if (options->common.json) {
        nlohmann::json out = {{"ids", reply.ids()}, {"existed", reply.existed()}, {"count", reply.ids_size()}};
        out["notes"] = std::vector<std::string>(reply.notes().begin(), reply.notes().end());
        std::cout << out.dump() << "\n";
      } else {
        std::cout << reply.ids_size() << " jobs (" << reply.ids_size() - existing << " queued, " << existing
                  << " already existed):";
        for (auto id : reply.ids()) std::cout << " " << id;
        std::cout << "\n";
        for (int i = 0; i < reply.notes_size(); ++i) {
          if (!reply.notes(i).empty()) std::cout << "job " << reply.ids(i) << ": " << reply.notes(i) << "\n";
        }
      }
      return kExitOk;
    });
  });
}

const RegisterCommand submit_command(register_submit);
const RegisterCommand sweep_command(register_sweep);

}  // namespace
}  // namespace pileflow::client

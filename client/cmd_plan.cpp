// `pileflow plan`: the estimated wall time and expected error of each fidelity for one job,
// and the cheapest that meets a tolerance (core/job/plan.h; docs/plan.md).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "client/cmd_common.h"
#include "client/command.h"
#include "core/job/plan.h"
#include "core/job/spec.h"
#include "core/util/json_number.h"

namespace pileflow::client {
namespace {

struct PlanArgs {
  std::string preset;
  std::vector<std::string> assignments;
  double tolerance = 0.1;
  std::string quantity = "profile";
  std::string table_file;
  bool json = false;
};


std::string duration_text(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds)) return "?";
  if (seconds < 1.0) {
    std::snprintf(buf, sizeof buf, "%.3g ms", seconds * 1e3);
  } else if (seconds < 120.0) {
    std::snprintf(buf, sizeof buf, "%.3g s", seconds);
  } else if (seconds < 7200.0) {
    std::snprintf(buf, sizeof buf, "%.3g min", seconds / 60.0);
  } else {
    std::snprintf(buf, sizeof buf, "%.3g h", seconds / 3600.0);
  }
  return buf;
}

int plan_command(const PlanArgs& args) {
  proto::JobSpec spec = job::preset(args.preset);
  for (const auto& a : args.assignments) job::apply_assignment(spec, a);
  spec.set_model(proto::MODEL_DEM);  // the plan compares models; DEM fields must be valid
  job::validate(spec);
  const job::PlanQuantity quantity = job::plan_quantity_from_name(args.quantity);
  if (!(args.tolerance > 0.0)) throw std::invalid_argument("--tolerance must be positive (a relative error)");
  job::PlanModel model;
  if (args.table_file.empty()) {
    model = job::default_plan_model();
  } else {
    std::ifstream in(args.table_file);
    if (!in) throw std::invalid_argument("cannot read " + args.table_file);
    std::ostringstream text;
    text << in.rdbuf();
    model = job::plan_model_from_csv(text.str());
  }
  const job::Plan plan = job::make_plan(spec, quantity, args.tolerance, model);
  if (plan.estimates.empty()) {
    throw std::invalid_argument("the speed/error table has no fidelity for dimension " +
                                std::to_string(spec.dimension()));
  }

  if (args.json) {
    nlohmann::json out;
    out["preset"] = args.preset;
    out["dimension"] = spec.dimension();
    out["quantity"] = job::to_string(quantity);
    out["tolerance"] = args.tolerance;
    out["estimated_grains"] = job::estimated_grains(spec);
    out["rates"] = {{"dem_grain_steps_per_s_2d", util::number_or_null(model.rates.dem_grain_steps_per_s_2d)},
                    {"dem_grain_steps_per_s_3d", util::number_or_null(model.rates.dem_grain_steps_per_s_3d)},
                    {"ndt_cell_steps_per_s", util::number_or_null(model.rates.ndt_cell_steps_per_s)},
                    {"dem_settle_s", model.rates.dem_settle_s}};
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& e : plan.estimates) {
      rows.push_back({{"fidelity", e.label},
                      {"model", e.fidelity.model == proto::MODEL_DEM ? "dem" : "ndt"},
                      {"sector_deg", e.fidelity.sector_deg},
                      {"work", e.work},
                      {"wall_s", util::number_or_null(e.wall_s)},
                      {"error", util::number_or_null(e.error)},
                      {"applicable", e.applicable},
                      {"note", e.note}});
    }
    out["fidelities"] = rows;
    out["choice"] = plan.choice ? nlohmann::json(plan.estimates[*plan.choice].label) : nlohmann::json(nullptr);
    std::cout << out.dump() << "\n";
    return 0;
  }

  std::printf("%s, %uD, about %.0f grains; question: %s, tolerance %g (relative)\n", args.preset.c_str(),
              spec.dimension(), job::estimated_grains(spec), job::to_string(quantity), args.tolerance);
  std::printf("%-38s %12s %12s  %s\n", "fidelity", "est. wall", "exp. error", "note");
  for (std::size_t i = 0; i < plan.estimates.size(); ++i) {
    const auto& e = plan.estimates[i];
    char error[32];
    std::snprintf(error, sizeof error, std::isfinite(e.error) ? "%.3f" : "-", e.error);
    std::string note = plan.choice == i ? "<- cheapest within tolerance" : "";
    if (!e.note.empty()) note += (note.empty() ? "" : "; ") + e.note;
    std::printf("%-38s %12s %12s  %s\n", e.label.c_str(), duration_text(e.wall_s).c_str(),
                e.applicable ? error : "n/a", note.c_str());
  }
  if (!plan.choice) {
    std::printf("no fidelity is expected to meet %g for %s; run replicates (seeds) and pool them\n",
                args.tolerance, job::to_string(quantity));
  }
  std::printf("(wall time: one core of this machine, unloaded; error: one run against the finest reference, "
              "from bench/RESULTS.md \"Speed against error\"; sectors: one sector run against the whole pile's mean, "
              "\"Periodic sectors against the whole pile\")\n");
  return 0;
}

const RegisterCommand kPlan([](CLI::App& app, int& exit_code) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* cmd = app.add_subcommand("plan", "estimated wall time and error of each fidelity for a job, "
                                             "and the cheapest that meets a tolerance");
  cmd->add_option("--preset", args->preset, preset_help())->required();
  cmd->add_option("--set", args->assignments, "override a JobSpec field: key=value (laboratory units; `pileflow presets NAME` lists every key, its value and unit)");
  cmd->add_option("--tolerance", args->tolerance, "largest acceptable relative error")->capture_default_str();
  cmd->add_option("--quantity", args->quantity,
                  "what the question is about: profile (h(r,t), L2), c or mu (fitted)")
      ->capture_default_str();
  cmd->add_option("--table", args->table_file, "a speed_vs_error.csv from bench_speed_vs_error instead of the built-in one");
  cmd->add_flag("--json", args->json, "print one JSON object");
  cmd->callback([args, &exit_code] {
    try {
      exit_code = plan_command(*args);
    } catch (const std::exception& e) {
      exit_code = report_error("plan", e);
    }
  });
});

}  // namespace
}  // namespace pileflow::client

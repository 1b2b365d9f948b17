// `pileflow run`: one job in process, without a daemon (ARCHITECTURE.md), or an explicit
// scene in core units (`--scene`).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "client/calibration.h"
#include "client/cmd_common.h"
#include "client/command.h"
#include "client/progress_bar.h"
#include "client/snapshot_files.h"
#include "core/dem/blowup.h"
#include "core/dem/scene.h"
#include "core/job/lammps_export.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "core/util/files.h"

namespace pileflow::client {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string preset;
  std::string spec_file;
  std::vector<std::string> assignments;
  std::string scene;
  std::string out_dir;
  std::string checkpoint_file;
  std::string resume_file;
  double checkpoint_every_s = 0.0;
  int threads = 1;
  bool json = false;
  std::string calibrated_from;  // a DEM job's --out directory or daemon job id
  std::string calibrate_on = "points";
  double calibrate_edge_mm = 0.0;
  std::string endpoint;
  std::string export_lammps_dir;
  std::string snapshot_format = "vtk";
};

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_outputs(const std::string& dir, const std::map<std::string, std::string>& files) {
  if (dir.empty()) return;
  fs::create_directories(dir);
  for (const auto& [name, content] : files) util::write_file_atomically(fs::path(dir) / name, content);
}

proto::JobSpec build_spec(const RunArgs& args) {
  proto::JobSpec spec;
  if (!args.spec_file.empty()) {
    const auto status = google::protobuf::util::JsonStringToMessage(read_file(args.spec_file), &spec);
    if (!status.ok()) throw std::runtime_error(args.spec_file + ": " + std::string(status.message()));
  } else {
    spec = job::preset(args.preset.empty() ? "small-2d" : args.preset);
  }
  for (const auto& a : args.assignments) job::apply_assignment(spec, a);
  return spec;
}

void print_human(const nlohmann::json& s, const proto::Result& result) {
  print_run_header(s);
  // Each fit's values with their standard errors, points and R², or why it gave none.
  std::printf("%-18s %-10s %12s %12s %7s %8s\n", "fit", "parameter", "value", "std error", "points", "R²");
  for (const auto& fit : result.fits()) {
    const FitStatus status = fit_status(fit);
    if (!status.ok) {
      std::printf("%-18s %s\n", fit.name().c_str(), status.flag().c_str());
      continue;
    }
    for (const auto& p : fit.parameters()) {
      std::printf("%-18s %-10s %12.5g %12.5g %7u %8.3g%s\n", fit.name().c_str(), p.name().c_str(), p.value(),
                  p.std_error(), fit.points_used(), fit.r_squared(), status.poor() ? "  POOR FIT: R² < 0" : "");
    }
  }
  if (s.contains("mass_balance") && s["mass_balance"].is_object()) {
    const auto& m = s["mass_balance"];
    const double mismatch = m.value("relative_mismatch", std::nan(""));
    std::printf("mass balance: the profile ends %+.1f %% of its starting volume away from a pile of constant packing "
                "(packing fraction %.3g -> %.3g: %s under vibration); the fluxes from the profile include that\n",
                100.0 * mismatch, m.value("packing_fraction_start", std::nan("")),
                m.value("packing_fraction_end", std::nan("")),
                mismatch > 0 ? "the pile dilated" : mismatch < 0 ? "the pile compacted" : "unchanged");
  }
}

int run_scene_command(const RunArgs& args) {
  const auto scene = nlohmann::json::parse(read_file(args.scene));
  const auto start = std::chrono::steady_clock::now();
  const dem::SceneOutput out = dem::run_scene(scene, args.threads);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::map<std::string, std::string> files{{"trajectory.csv", out.trajectory_csv}, {"energy.csv", out.energy_csv}};
  write_outputs(args.out_dir, files);
  nlohmann::json s;
  s["grains_initial"] = out.grains;
  s["grains_removed"] = 0;
  s["repose_slope"] = nullptr;
  s["steps"] = out.steps;
  s["simulated_s"] = out.simulated;  // core time units for scenes
  s["wall_s"] = wall;
  s["grain_steps_per_s"] = wall > 0 ? static_cast<double>(out.steps * out.grains) / wall : 0.0;
  s["state_hash"] = out.state_hash;
  s["files"] = args.out_dir.empty() ? nlohmann::json::array() : nlohmann::json{"trajectory.csv", "energy.csv"};
  if (args.json) {
    std::cout << s.dump() << "\n";
  } else {
    std::printf("%s grains, %s steps, state %s\n", s["grains_initial"].dump().c_str(), s["steps"].dump().c_str(),
                out.state_hash.c_str());
  }
  return 0;
}

nlohmann::json misfits_json(const std::vector<ndt::Misfit>& misfits, const char* position) {
  nlohmann::json out = nlohmann::json::array();
  for (const ndt::Misfit& m : misfits) {
    out.push_back({{position, m.position},
                   {"points", m.points},
                   {"rms_mm", m.rms_mm},
                   {"relative_l2", std::isfinite(m.relative_l2) ? nlohmann::json(m.relative_l2) : nlohmann::json()}});
  }
  return out;
}

// The JSON summary's "calibrated_from": which estimator, its c and mu and, for the profile
// fit, its errors and misfits beside those of the point fit on the same profiles.
nlohmann::json calibration_json(const Calibration& calibration) {
  nlohmann::json j = {{"source", calibration.source},
                      {"estimator", to_string(calibration.estimator)},
                      {"fit", calibration.fit},
                      {"c", calibration.c},
                      {"mu", calibration.mu}};
  if (!calibration.points_fit.empty()) {
    j["points"] = {{"fit", calibration.points_fit}, {"c", calibration.points_c}, {"mu", calibration.points_mu}};
    if (calibration.points_misfit && calibration.points_misfit->ok) {
      j["points"]["profile_relative_l2"] = calibration.points_misfit->relative_l2;
    }
  }
  if (const auto& f = calibration.profile_fit) {
    j["c_err"] = f->c_err;
    j["mu_err"] = f->mu_err;
    j["correlation"] = f->correlation;
    j["profile_relative_l2"] = f->relative_l2;
    j["profile_rms_mm"] = f->rms_mm;
    j["profile_relative_change"] = f->relative_change;
    j["profile_points"] = f->points;
    j["profile_frames"] = f->frames;
    j["model_runs"] = f->solves;
    j["misfit_by_radius"] = misfits_json(f->by_radius, "r_mm");
    j["misfit_by_time"] = misfits_json(f->by_time, "t_s");
  }
  return j;
}

// A few evenly spaced entries of a misfit list, as "position: relative %".
std::string sampled_misfits(const std::vector<ndt::Misfit>& misfits, const char* unit) {
  std::string line;
  constexpr std::size_t kShown = 6;
  for (std::size_t n = 0; n < kShown && misfits.size() > 1; ++n) {
    const ndt::Misfit& m = misfits[n * (misfits.size() - 1) / (kShown - 1)];
    char text[64];
    std::snprintf(text, sizeof text, "%s%.3g %s: %.1f %%", line.empty() ? "" : ", ", m.position, unit,
                  100.0 * m.relative_l2);
    line += text;
  }
  return line;
}

void print_calibration(const Calibration& calibration) {
  const auto& f = calibration.profile_fit;
  if (!f) {
    std::printf("calibrated from %s (points, %s fit): c = %.5g, mu = %.5g\n", calibration.source.c_str(),
                calibration.fit.c_str(), calibration.c, calibration.mu);
    return;
  }
  std::printf("calibrated from %s (profile fit, %zu heights in %zu frames, %zu model runs): c = %.5g +- %.2g, "
              "mu = %.5g +- %.2g, correlation %.3f\n",
              calibration.source.c_str(), f->points, f->frames, f->solves, f->c, f->c_err, f->mu, f->mu_err,
              f->correlation);
  std::printf("  misfit of h(r, t): %.1f %% relative L2 (rms %.3g mm; the pile changed by %.1f %%)\n",
              100.0 * f->relative_l2, f->rms_mm, 100.0 * f->relative_change);
  if (calibration.points_misfit && calibration.points_misfit->ok) {
    std::printf("  the point fit (%s: c = %.5g, mu = %.5g) misses the same profiles by %.1f %%\n",
                calibration.points_fit.c_str(), calibration.points_c, calibration.points_mu,
                100.0 * calibration.points_misfit->relative_l2);
  }
  std::printf("  misfit by radius: %s\n", sampled_misfits(f->by_radius, "mm").c_str());
  std::printf("  misfit by time: %s\n", sampled_misfits(f->by_time, "s").c_str());
}

int run_job_command(const RunArgs& args) {
  proto::JobSpec spec = build_spec(args);
  std::optional<Calibration> calibration;
  if (!args.calibrated_from.empty()) {
    for (const auto& a : args.assignments) {
      if (a.rfind("ndt_c=", 0) == 0 || a.rfind("ndt_mu=", 0) == 0) {
        throw std::invalid_argument("--calibrated-from gives ndt_c and ndt_mu; do not --set them too");
      }
    }
    ConnectionOptions connection;
    connection.endpoint = args.endpoint;
    CalibrationOptions calibration_options;
    calibration_options.estimator = parse_estimator(args.calibrate_on);
    calibration_options.cells = spec.ndt_cells();
    calibration_options.edge_exclusion_mm = args.calibrate_edge_mm;
    calibration = load_calibration(args.calibrated_from, connection, calibration_options);
    apply_calibration(*calibration, spec);
  }
  job::validate(spec);
  job::Hooks hooks;
  const bool show_progress = !args.json && isatty(STDERR_FILENO);
  ProgressBar bar;
  if (show_progress) {
    hooks.progress = [&](const job::Progress& p) { bar.update(p.fraction, p.stage, p.sim_time_s); };
  }
  if (!args.checkpoint_file.empty()) {
    hooks.checkpoint = [&](std::string&& bytes) { util::write_file_atomically(args.checkpoint_file, bytes); };
    if (args.checkpoint_every_s > 0) hooks.checkpoint_every = std::chrono::duration<double>(args.checkpoint_every_s);
  }
  if (!args.export_lammps_dir.empty()) {
    // Refused before the run, not after its settling.
    if (const std::string why = job::lammps_export_refusal(spec); !why.empty()) {
      throw std::invalid_argument("--export-lammps: " + why);
    }
    hooks.settled = [&](const dem::World& world) {
      fs::create_directories(args.export_lammps_dir);
      for (const auto& [name, content] : job::lammps_export(spec, world)) {
        util::write_file_atomically(fs::path(args.export_lammps_dir) / name, content);
      }
    };
  }
  if (args.snapshot_format != "vtk" && args.snapshot_format != "lammps") {
    throw std::invalid_argument("invalid --snapshots = " + args.snapshot_format + ": allowed vtk or lammps");
  }
  std::optional<SnapshotFiles> snapshots;
  if (spec.snapshot_every_s() > 0.0) {
    if (args.out_dir.empty()) {
      throw std::invalid_argument("snapshot_every_s = " + job::format_number(spec.snapshot_every_s()) +
                                  " needs --out DIR (the snapshots go to DIR/snapshots)");
    }
    snapshots.emplace(fs::path(args.out_dir) / "snapshots", args.snapshot_format);
    hooks.snapshot = [&](const interop::GrainSnapshot& snapshot) { snapshots->write(snapshot); };
  }
  std::string resume;
  job::RunOptions options;
  options.threads = args.threads;
  if (calibration && spec.ndt_initial().rfind("job:", 0) == 0) {
    if (!calibration->settled_profile) {
      throw std::invalid_argument("ndt_initial = " + spec.ndt_initial() + ": " + calibration->source +
                                  " has no settled_profile.csv");
    }
    options.initial_profile = &*calibration->settled_profile;
  }
  if (!args.resume_file.empty()) {
    resume = read_file(args.resume_file);
    options.resume = &resume;
  }
  job::Output out = job::run(spec, hooks, options);
  if (show_progress) bar.finish();
  if (calibration) out.summary["calibrated_from"] = calibration_json(*calibration);
  // "files" lists what was written: nothing without --out, else the outputs and summary.json.
  if (args.out_dir.empty()) {
    out.summary["files"] = nlohmann::json::array();
  } else {
    out.summary["files"].push_back("summary.json");
  }
  write_outputs(args.out_dir, out.files);
  if (snapshots) snapshots->finish();
  if (!args.out_dir.empty()) {
    util::write_file_atomically(fs::path(args.out_dir) / "summary.json", out.summary.dump(2) + "\n");
  }
  if (args.json) {
    std::cout << out.summary.dump() << "\n";
  } else {
    if (calibration) print_calibration(*calibration);
    print_human(out.summary, out.result);
    if (!args.out_dir.empty()) std::printf("outputs in %s\n", args.out_dir.c_str());
  }
  return 0;
}

const RegisterCommand kRun([](CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "run one job (or a scene) in this process, without a daemon");
  cmd->add_option("--preset", args->preset, preset_help());
  cmd->add_option("--spec", args->spec_file, "a JobSpec as JSON (instead of a preset)");
  cmd->add_option("--set", args->assignments, "override a JobSpec field: key=value (laboratory units; `pileflow presets NAME` lists every key, its value and unit)");
  cmd->add_option("--scene", args->scene, "run an explicit scene file (core units) instead of a job");
  cmd->add_option("--out", args->out_dir, "write the output files into this directory");
  cmd->add_option("--threads", args->threads, "worker threads (the result does not depend on it)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--checkpoint", args->checkpoint_file, "write checkpoints to this file");
  cmd->add_option("--checkpoint-every", args->checkpoint_every_s, "wall seconds between checkpoints");
  cmd->add_option("--resume", args->resume_file, "resume from a checkpoint file");
  cmd->add_flag("--json", args->json, "print one JSON object");
  CLI::Option* calibrated_from = cmd->add_option("--calibrated-from", args->calibrated_from,
                  "model=ndt with c and mu from a finished DEM job: its --out DIR, or a pileflowd job id "
                  "(with ndt_initial=job:..., that job's settled profile is the initial pile)");
  cmd->add_option("--calibrate-on", args->calibrate_on,
                  "with --calibrated-from: points (the job's fit of v_bar against slope) or profile (fit the model "
                  "to the job's whole h(r, t); docs/ndt.md compares them)")
      ->capture_default_str()
      ->needs(calibrated_from);
  cmd->add_option("--calibrate-edge-mm", args->calibrate_edge_mm,
                  "with --calibrate-on profile: leave the bins within this distance of the disk edge out of the fit")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->needs(calibrated_from);
  cmd->add_option("--endpoint", args->endpoint, "pileflowd endpoint for --calibrated-from ID");
  cmd->add_option("--export-lammps", args->export_lammps_dir,
                  "write the settled pile as a LAMMPS data file and input script (pile.data, in.pile) here");
  cmd->add_option("--snapshots", args->snapshot_format,
                  "with --set snapshot_every_s=S: the snapshots' format in --out DIR/snapshots, vtk (.vtp + .pvd, "
                  "ParaView) or lammps (dump text, OVITO)")
      ->capture_default_str();
  cmd->callback([args, &exit_code] {
    try {
      exit_code = args->scene.empty() ? run_job_command(*args) : run_scene_command(*args);
    } catch (const std::exception& e) {
      exit_code = report_error("run", e);
    }
  });
});

}  // namespace
}  // namespace pileflow::client

// pileflow analyze FILE: the analysis of a laboratory profile file (SPEC §9), in process.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "client/cmd_common.h"
#include "client/command.h"
#include "core/analysis/analysis.h"
#include "core/analysis/number_text.h"
#include "core/job/dump_job.h"
#include "server/checkpoint_file.h"

namespace pileflow::client {
namespace {

namespace fs = std::filesystem;
using namespace pileflow::analysis;

struct AnalyzeOptions {
  std::string file;
  bool json = false;
  std::string out_dir;
  std::vector<double> radii_mm{5.0, 15.0, 25.0, 35.0};
  std::string detrend = "quadratic";
  double flux_window_s = 0.1;
  double slope_half_window_mm = 5.0;
  std::string format = "lab";
  job::DumpSetup dump;
  std::string up = "z";
  bool radii_given = false;
};

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// One line per interval (one per match when it has none): the match's window, velocity,
// error and refusal beside the interval's Dt, shift, f_cc, second-peak ratio, dropouts,
// refusal and kept flag.
std::string pattern_csv(const LabAnalysis& lab) {
  std::string out =
      "t_s,r_mm,window,half_window_mm,usable_fraction,v_t0_mm_s,v_t0_err_mm_s,match_refusal,"
      "dt_s,shift_mm,f_cc,second_peak_ratio,dropout_fraction,refusal,kept\n";
  for (const auto& m : lab.pattern_matches) {
    const std::string match = number_text(m.t_s) + "," + number_text(m.r_mm) + "," + to_string(m.window) + "," +
                              number_text(m.half_window_mm) + "," + number_text(m.usable_fraction) + "," +
                              number_text(m.velocity_mm_s) + "," + number_text(m.velocity_err_mm_s) + "," +
                              to_string(m.refusal) + ",";
    if (m.intervals.empty()) out += match + "NaN,NaN,NaN,NaN,NaN,-,0\n";
    for (const auto& i : m.intervals) {
      out += match + number_text(i.dt_s) + "," + number_text(i.shift_mm) + "," + number_text(i.correlation) + "," +
             number_text(i.second_peak_ratio) + "," + number_text(i.dropout_fraction) + "," + to_string(i.refusal) +
             "," + (i.kept ? "1" : "0") + "\n";
    }
  }
  return out;
}

nlohmann::json summary_json(const LabAnalysis& lab) {
  const auto& fits = lab.result.fits;
  nlohmann::json j;
  j["c"] = number(fits.ndt_bulk_mu_fixed.parameters[0].value);
  j["c_err"] = number(fits.ndt_bulk_mu_fixed.parameters[0].std_error);
  j["c0"] = number(fits.ndt_surface.parameters[0].value);
  j["c0_err"] = number(fits.ndt_surface.parameters[0].std_error);
  j["mu"] = lab.mu;
  j["points_used"] = fits.ndt_bulk_mu_fixed.used.size();
  j["points_used_c0"] = fits.ndt_surface.used.size();
  j["points_refused_c0"] = fits.ndt_surface.refused.size();
  j["v_vib_mm_s"] = lab.v_vib_mm_s;
  j["warnings"] = lab.warnings;
  j["analysis"] = fits_json(lab.result);
  nlohmann::json windows = nlohmann::json::array();
  for (const auto& m : lab.pattern_matches) {
    nlohmann::json intervals = nlohmann::json::array();
    for (const auto& i : m.intervals) {
      intervals.push_back({{"dt_s", i.dt_s}, {"shift_mm", number(i.shift_mm)}, {"f_cc", number(i.correlation)},
                           {"second_peak_ratio", number(i.second_peak_ratio)},
                           {"dropout_fraction", i.dropout_fraction}, {"refusal", to_string(i.refusal)}});
    }
    windows.push_back({{"t_s", m.t_s}, {"r_mm", m.r_mm}, {"window", to_string(m.window)},
                       {"half_window_mm", m.half_window_mm}, {"usable_fraction", m.usable_fraction},
                       {"matches_kept", m.kept}, {"v_t0_mm_s", number(m.velocity_mm_s)},
                       {"v_t0_err_mm_s", number(m.velocity_err_mm_s)},
                       {"matched_v_t0_mm_s", number(m.matched_velocity_mm_s)},
                       {"refusal", to_string(m.refusal)}, {"intervals", intervals}});
  }
  j["surface_velocity"] = windows;
  return j;
}

std::string general(double v) {
  if (!std::isfinite(v)) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

std::string cell(double v, int width, int precision) {
  char buffer[64];
  if (!std::isfinite(v)) std::snprintf(buffer, sizeof buffer, "%*s", width, "-");
  else std::snprintf(buffer, sizeof buffer, "%*.*f", width, precision, v);
  return buffer;
}

void print_table(const LabAnalysis& lab, std::ostream& out) {
  out << "     t_s   r_mm    h_mm   slope  q_mm2_s  v_bar_mm_s  v_t0_mm_s  v_t0_err  window  surface match\n";
  for (std::size_t i = 0; i < lab.result.measurements.size(); ++i) {
    const auto& r = lab.result.measurements[i];
    out << cell(r.t_s, 8, 3) << cell(r.r_mm, 7, 1) << cell(r.h_mm, 8, 3) << cell(r.slope, 8, 4)
        << cell(r.q_mm2_s, 9, 4) << cell(r.v_bar_mm_s, 12, 4) << cell(r.v_t0_mm_s, 11, 4)
        << cell(r.v_t0_err_mm_s, 10, 4) << "  " << to_string(lab.pattern_matches[i].window) << "  "
        << (r.v_t0_refusal.empty() ? "kept" : "refused: " + r.v_t0_refusal) << "\n";
  }
  const auto line = [&](const FitResult& f, const char* label) {
    const auto& p = f.parameters[0];
    out << label << " " << p.name << " = " << general(p.value) << " ± " << general(p.std_error)
        << "  (" << f.used.size() << " points used, " << f.refused.size() << " refused";
    if (std::isfinite(f.slope_min)) out << ", slopes " << cell(f.slope_min, 0, 3) << ".." << cell(f.slope_max, 0, 3);
    out << ", R² " << cell(f.r_squared, 0, 3) << ")" << (f.ok ? "" : "  NOT FITTED: ") << (f.ok ? "" : f.note) << "\n";
  };
  out << "\nmu fixed to the repose slope " << lab.mu << ", v_vib = " << cell(lab.v_vib_mm_s, 0, 2) << " mm/s\n";
  line(lab.result.fits.ndt_bulk_mu_fixed, "bulk   ");
  line(lab.result.fits.ndt_surface, "surface");
  const auto& free = lab.result.fits.ndt_bulk;
  out << "beside: c, mu free: c = " << general(free.parameters[0].value) << " ± "
      << general(free.parameters[0].std_error) << ", mu = " << general(free.parameters[1].value) << " ± "
      << general(free.parameters[1].std_error) << ", correlation " << cell(free.correlation, 0, 3)
      << (free.ok ? "" : "  (" + free.note + ")") << "\n";
  const auto& surface = lab.result.fits.ndt_surface;
  std::map<std::string, std::size_t> reasons;
  for (const auto& refused : surface.refused) {
    const std::string reason = to_string(refused.reason);
    ++reasons[refused.detail.empty() ? reason : reason + ": " + refused.detail];
  }
  if (!reasons.empty()) {
    out << "surface points refused:";
    for (const auto& [reason, count] : reasons) out << " " << count << " " << reason << ";";
    out << "\n";
  }
  for (const auto& warning : lab.warnings) out << "WARNING: " << warning << "\n";
}

// A LAMMPS/LIGGGHTS dump: the analysis of our own DEM jobs on its grains.
int run_analyze_dump(const AnalyzeOptions& options) {
  job::DumpSetup setup = options.dump;
  if (options.up.size() != 1) throw std::invalid_argument("invalid --up = " + options.up + ": allowed y or z");
  setup.up = options.up[0];
  setup.flux_window_s = options.flux_window_s;
  setup.slope_half_window_mm = options.slope_half_window_mm;
  if (options.radii_given) setup.radii_mm = options.radii_mm;
  const auto frames = interop::read_lammps_dump(options.file);
  const job::Output out = job::analyze_dump(frames, setup);
  if (!options.out_dir.empty()) {
    fs::create_directories(options.out_dir);
    for (const auto& [name, content] : out.files) {
      server::write_file_atomically(fs::path(options.out_dir) / name, content);
    }
    server::write_file_atomically(fs::path(options.out_dir) / "summary.json", out.summary.dump(2) + "\n");
  }
  if (options.json) {
    std::cout << out.summary.dump() << "\n";
  } else {
    std::cout << options.file << ": " << out.summary["frames"].dump() << " frames from step " << setup.start_step
              << " on, velocity profiles from " << out.summary.value("velocity_profiles_from", "") << "\n";
    print_run_summary(out.summary);
  }
  return 0;
}

int run_analyze(const AnalyzeOptions& options) {
  if (options.format == "lammps-dump") return run_analyze_dump(options);
  std::ifstream in(options.file);
  if (!in) throw std::runtime_error("cannot open '" + options.file + "'");
  const LabProfiles profiles = read_lab_profiles(in, options.file);
  LabOptions lab_options;
  lab_options.radii_mm = options.radii_mm;
  lab_options.flux_window_s = options.flux_window_s;
  lab_options.slope_half_window_mm = options.slope_half_window_mm;
  lab_options.pattern.detrend = options.detrend == "linear" ? Detrend::linear : Detrend::quadratic;
  const LabAnalysis lab = analyze_laboratory(profiles, lab_options);

  if (!options.out_dir.empty()) {
    fs::create_directories(options.out_dir);
    const auto write = [&](const std::string& name, const std::string& text) {
      std::ofstream file(fs::path(options.out_dir) / name);
      file << text;
      if (!file) throw std::runtime_error("cannot write " + (fs::path(options.out_dir) / name).string());
    };
    write("measurements.csv", measurements_csv(lab.result.measurements));
    write("surface_velocity.csv", pattern_csv(lab));
    write("fits.json", summary_json(lab).dump(2) + "\n");
  }
  if (options.json) std::cout << summary_json(lab).dump(2) << "\n";
  else print_table(lab, std::cout);

  return lab.result.fits.ndt_bulk_mu_fixed.ok ? 0 : 1;
}

const RegisterCommand analyze_command([](CLI::App& app, int& exit_code) {
  auto options = std::make_shared<AnalyzeOptions>();
  CLI::App* command = app.add_subcommand(
      "analyze", "Analyse a laboratory profile file, or a LAMMPS/LIGGGHTS dump (--format lammps-dump)");
  command->add_option("FILE", options->file,
                      "profile file in the '# pileflow-profiles v1' format, or a LAMMPS text dump (plain or .gz)")
      ->required();
  command->add_option("--format", options->format, "lab (profile file, the default) or lammps-dump")
      ->check(CLI::IsMember({"lab", "lammps-dump"}));
  job::DumpSetup& dump = options->dump;
  command->add_option("--dimension", dump.dimension, "dump: 2 (plane of x and the up axis) or 3")
      ->check(CLI::IsMember({2, 3}));
  command->add_option("--up", options->up, "dump: the axis against gravity, y or z");
  command->add_option("--length-mm", dump.length_mm, "dump: its length unit in mm");
  command->add_option("--time-s", dump.time_s, "dump: its time unit in s");
  command->add_option("--timestep", dump.timestep, "dump: the run's time step in its time units");
  command->add_option("--disk-radius-mm", dump.disk_radius_mm, "dump: the disk radius R in mm");
  command->add_option("--amplitude-mm", dump.amplitude_mm, "dump: the vibration amplitude A in mm");
  command->add_option("--frequency-hz", dump.frequency_hz, "dump: the vibration frequency f in Hz");
  command->add_option("--grain-diameter-mm", dump.grain_diameter_mm,
                      "dump: largest grain diameter d in mm (default: the largest in the dump; needed without a "
                      "diameter or radius column)");
  command->add_option("--repose-slope", dump.repose_slope, "dump: tan(theta_c) (default: measured on the first frame)");
  command->add_option("--start-step", dump.start_step, "dump: the step that is t = 0 (end of the ramp)");
  command->add_option("--exclude-type", dump.exclude_types, "dump: atom types to leave out (floor grains)")
      ->delimiter(',');
  command->add_option("--column-width-mm", dump.column_width_mm, "dump: velocity-profile column width in mm");
  command->add_option("--velocity-periods", dump.velocity_periods, "dump: displacement window in vibration periods");
  command->add_flag("--json", options->json, "print the result as JSON");
  command->add_option("--out", options->out_dir, "also write measurements.csv, surface_velocity.csv, fits.json here");
  command->add_option("--r", options->radii_mm, "analysis radii in mm, comma-separated")
      ->delimiter(',')
      ->each([options](const std::string&) { options->radii_given = true; });
  command->add_option("--detrend", options->detrend, "pattern-matching detrend: quadratic or linear (the study's)")
      ->check(CLI::IsMember({"quadratic", "linear"}));
  command->add_option("--flux-window", options->flux_window_s, "flux window dt_s in s")->check(CLI::PositiveNumber);
  command->add_option("--slope-half-window", options->slope_half_window_mm, "slope fit half window in mm")
      ->check(CLI::PositiveNumber);
  command->callback([options, &exit_code] {
    try {
      exit_code = run_analyze(*options);
    } catch (const std::exception& e) {
      std::cerr << "pileflow analyze: " << e.what() << "\n";
      exit_code = 1;
    }
  });
});

}  // namespace
}  // namespace pileflow::client

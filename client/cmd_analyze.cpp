// pileflow analyze FILE: the analysis of a laboratory profile file (SPEC §9), in process.
#include <algorithm>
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
#include "core/util/files.h"
#include "core/util/json_number.h"

namespace pileflow::client {
namespace {

namespace fs = std::filesystem;
using namespace pileflow::analysis;

struct AnalyzeOptions {
  std::string file;
  bool json = false;
  std::string out_dir;
  std::vector<double> radii_mm;       // empty: the study's radii scaled to the file's disk
  std::string detrend = "quadratic";
  double flux_window_s = 0.0;         // 0: the default (or the file's, with --job-parameters)
  double slope_half_window_mm = 0.0;  // 0: likewise
  bool job_parameters = false;        // the analysis parameters the file's header carries
  std::string format = "lab";
  job::DumpSetup dump;
  std::string up = "z";
};

// The parameters an analysis runs with, and where each came from.
struct Parameters {
  std::vector<double> radii_mm;
  double flux_window_s = 0, slope_half_window_mm = 0;
  std::string radii_from, flux_from, slope_from;
};

// The study's analysis radii and slope window on its 40 mm disk.
constexpr double kStudyDiskMm = 40.0;
const std::vector<double> kStudyRadiiMm = {5.0, 15.0, 25.0, 35.0};
constexpr double kStudySlopeHalfWindowMm = 5.0;
constexpr double kDefaultFluxWindowS = 0.1;

std::string list_text(const std::vector<double>& values) {
  std::string text;
  for (double v : values) text += (text.empty() ? "" : ",") + number_text(v);
  return text;
}

Parameters choose_parameters(const AnalyzeOptions& options, const LabHeader& header) {
  const double disk = header.disk_radius_mm;
  const bool carried = !header.analysis_r_mm.empty() || header.flux_window_s > 0 || header.slope_half_window_mm > 0;
  if (options.job_parameters && !carried) {
    throw std::invalid_argument("--job-parameters: " + options.file +
                                " carries no analysis parameters in its header (only the profiles.csv of a "
                                "pileflow job does: analysis_r_mm, flux_window_s, slope_half_window_mm)");
  }
  Parameters p;
  if (!options.radii_mm.empty()) {
    p.radii_mm = options.radii_mm, p.radii_from = "--r";
  } else if (options.job_parameters && !header.analysis_r_mm.empty()) {
    p.radii_mm = header.analysis_r_mm, p.radii_from = "the job's, from the file header";
  } else {
    for (double r : kStudyRadiiMm) p.radii_mm.push_back(r * disk / kStudyDiskMm);
    p.radii_from = disk == kStudyDiskMm ? "the study's" : "the study's 5, 15, 25, 35 mm scaled to R = " + number_text(disk) + " mm";
  }
  for (double r : p.radii_mm) {
    if (!(r > 0.0 && r < disk)) {
      throw std::invalid_argument("--r " + number_text(r) + " mm: outside the disk of " + options.file +
                                  " (disk_radius_mm " + number_text(disk) + "); allowed 0 < r < " + number_text(disk));
    }
  }
  if (options.flux_window_s > 0) {
    p.flux_window_s = options.flux_window_s, p.flux_from = "--flux-window";
  } else if (options.job_parameters && header.flux_window_s > 0) {
    p.flux_window_s = header.flux_window_s, p.flux_from = "the job's";
  } else {
    p.flux_window_s = kDefaultFluxWindowS, p.flux_from = "default";
  }
  if (options.slope_half_window_mm > 0) {
    p.slope_half_window_mm = options.slope_half_window_mm, p.slope_from = "--slope-half-window";
  } else if (options.job_parameters && header.slope_half_window_mm > 0) {
    p.slope_half_window_mm = header.slope_half_window_mm, p.slope_from = "the job's";
  } else {
    p.slope_half_window_mm = std::min(kStudySlopeHalfWindowMm, kStudySlopeHalfWindowMm * disk / kStudyDiskMm);
    p.slope_from = disk >= kStudyDiskMm ? "the study's" : "the study's 5 mm scaled to R";
  }
  return p;
}

nlohmann::json parameters_json(const Parameters& p, const AnalyzeOptions& options) {
  return {{"radii_mm", p.radii_mm}, {"radii_from", p.radii_from}, {"flux_window_s", p.flux_window_s},
          {"flux_window_from", p.flux_from}, {"slope_half_window_mm", p.slope_half_window_mm},
          {"slope_half_window_from", p.slope_from}, {"detrend", options.detrend}};
}

std::string parameters_line(const Parameters& p, const AnalyzeOptions& options, const LabHeader& header) {
  std::string text = "analysis: r = " + list_text(p.radii_mm) + " mm (" + p.radii_from + "), flux window " +
                     number_text(p.flux_window_s) + " s (" + p.flux_from + "), slope half-window " +
                     number_text(p.slope_half_window_mm) + " mm (" + p.slope_from + "), detrend " + options.detrend +
                     "\n";
  const bool carried = !header.analysis_r_mm.empty() || header.flux_window_s > 0 || header.slope_half_window_mm > 0;
  if (carried && !options.job_parameters) {
    text += "the file carries its job's analysis (r = " + list_text(header.analysis_r_mm) + " mm, flux window " +
            number_text(header.flux_window_s) + " s, slope half-window " + number_text(header.slope_half_window_mm) +
            " mm): --job-parameters repeats it\n";
  }
  return text;
}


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

nlohmann::json summary_json(const LabAnalysis& lab, const nlohmann::json& parameters) {
  const auto& fits = lab.result.fits;
  nlohmann::json j;
  j["parameters"] = parameters;
  j["c_ok"] = fits.ndt_bulk_mu_fixed.ok;
  j["c_note"] = fits.ndt_bulk_mu_fixed.note;
  j["c_r_squared"] = util::number_or_null(fits.ndt_bulk_mu_fixed.r_squared);
  j["c"] = util::number_or_null(fits.ndt_bulk_mu_fixed.parameters[0].value);
  j["c_err"] = util::number_or_null(fits.ndt_bulk_mu_fixed.parameters[0].std_error);
  j["c0"] = util::number_or_null(fits.ndt_surface.parameters[0].value);
  j["c0_err"] = util::number_or_null(fits.ndt_surface.parameters[0].std_error);
  j["mu"] = lab.mu;
  j["points_used"] = fits.ndt_bulk_mu_fixed.used.size();
  j["points_used_c0"] = fits.ndt_surface.used.size();
  j["points_refused_c0"] = fits.ndt_surface.refused.size();
  j["v_vib_mm_s"] = lab.v_vib_mm_s;
  j["warnings"] = lab.warnings;
  j["analysis"] = analysis::fits_json(lab.result);
  nlohmann::json windows = nlohmann::json::array();
  for (const auto& m : lab.pattern_matches) {
    nlohmann::json intervals = nlohmann::json::array();
    for (const auto& i : m.intervals) {
      intervals.push_back({{"dt_s", i.dt_s}, {"shift_mm", util::number_or_null(i.shift_mm)}, {"f_cc", util::number_or_null(i.correlation)},
                           {"second_peak_ratio", util::number_or_null(i.second_peak_ratio)},
                           {"dropout_fraction", i.dropout_fraction}, {"refusal", to_string(i.refusal)}});
    }
    windows.push_back({{"t_s", m.t_s}, {"r_mm", m.r_mm}, {"window", to_string(m.window)},
                       {"half_window_mm", m.half_window_mm}, {"usable_fraction", m.usable_fraction},
                       {"matches_kept", m.kept}, {"v_t0_mm_s", util::number_or_null(m.velocity_mm_s)},
                       {"v_t0_err_mm_s", util::number_or_null(m.velocity_err_mm_s)},
                       {"matched_v_t0_mm_s", util::number_or_null(m.matched_velocity_mm_s)},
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

// Why the c fit left a row out, by row index.
std::map<std::size_t, std::string> refusal_reasons(const FitResult& fit) {
  std::map<std::size_t, std::string> reasons;
  for (const auto& refused : fit.refused) {
    const std::string reason = to_string(refused.reason);
    reasons[refused.index] = refused.detail.empty() ? reason : reason + ": " + refused.detail;
  }
  return reasons;
}

void print_table(const LabAnalysis& lab, std::ostream& out) {
  const auto bulk_refused = refusal_reasons(lab.result.fits.ndt_bulk_mu_fixed);
  out << "     t_s   r_mm    h_mm   slope  q_mm2_s  v_bar_mm_s  v_t0_mm_s  v_t0_err  window  c fit | surface match\n";
  for (std::size_t i = 0; i < lab.result.measurements.size(); ++i) {
    const auto& r = lab.result.measurements[i];
    const auto bulk = bulk_refused.find(i);
    out << cell(r.t_s, 8, 3) << cell(r.r_mm, 7, 1) << cell(r.h_mm, 8, 3) << cell(r.slope, 8, 4)
        << cell(r.q_mm2_s, 9, 4) << cell(r.v_bar_mm_s, 12, 4) << cell(r.v_t0_mm_s, 11, 4)
        << cell(r.v_t0_err_mm_s, 10, 4) << "  " << to_string(lab.pattern_matches[i].window) << "  "
        << (bulk == bulk_refused.end() ? "used" : "refused: " + bulk->second) << " | "
        << (r.v_t0_refusal.empty() ? "kept" : "refused: " + r.v_t0_refusal) << "\n";
  }
  const auto line = [&](const FitResult& f, const char* label) {
    const auto& p = f.parameters[0];
    out << label << " " << p.name << " = " << general(p.value) << " ± " << general(p.std_error)
        << "  (" << f.used.size() << " points used, " << f.refused.size() << " refused";
    if (std::isfinite(f.slope_min)) out << ", slopes " << cell(f.slope_min, 0, 3) << ".." << cell(f.slope_max, 0, 3);
    out << ", R² " << cell(f.r_squared, 0, 3) << ")" << (f.ok ? "" : "  NOT FITTED: ") << (f.ok ? "" : f.note)
        << (f.ok && f.r_squared < 0 ? "  POOR FIT: R² < 0, it explains less than a constant" : "") << "\n";
  };
  out << "\nmu fixed to the repose slope " << lab.mu << ", v_vib = " << cell(lab.v_vib_mm_s, 0, 2) << " mm/s\n";
  line(lab.result.fits.ndt_bulk_mu_fixed, "bulk   ");
  line(lab.result.fits.ndt_surface, "surface");
  const auto& free = lab.result.fits.ndt_bulk;
  out << "beside: c, mu free: c = " << general(free.parameters[0].value) << " ± "
      << general(free.parameters[0].std_error) << ", mu = " << general(free.parameters[1].value) << " ± "
      << general(free.parameters[1].std_error) << ", correlation " << cell(free.correlation, 0, 3)
      << (free.ok ? "" : "  (" + free.note + ")") << "\n";
  for (const auto* fit : {&lab.result.fits.ndt_bulk_mu_fixed, &lab.result.fits.ndt_surface}) {
    std::map<std::string, std::size_t> reasons;
    for (const auto& [index, reason] : refusal_reasons(*fit)) ++reasons[reason];
    if (reasons.empty()) continue;
    out << (fit == &lab.result.fits.ndt_surface ? "surface" : "bulk") << " points refused:";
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
  setup.flux_window_s = options.flux_window_s > 0 ? options.flux_window_s : kDefaultFluxWindowS;
  setup.slope_half_window_mm =
      options.slope_half_window_mm > 0 ? options.slope_half_window_mm : kStudySlopeHalfWindowMm;
  if (!options.radii_mm.empty()) setup.radii_mm = options.radii_mm;
  const auto frames = interop::read_lammps_dump(options.file);
  const job::Output out = job::analyze_dump(frames, setup);
  if (!options.out_dir.empty()) {
    fs::create_directories(options.out_dir);
    for (const auto& [name, content] : out.files) {
      util::write_file_atomically(fs::path(options.out_dir) / name, content);
    }
    util::write_file_atomically(fs::path(options.out_dir) / "summary.json", out.summary.dump(2) + "\n");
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
  if (!in) throw std::invalid_argument("cannot open '" + options.file + "'");
  const LabProfiles profiles = read_lab_profiles(in, options.file);
  if (profiles.series.t_s.size() < 2) {
    throw std::invalid_argument(options.file + " holds " + std::to_string(profiles.series.t_s.size()) +
                                " profile; the analysis needs a time series (a job's settled_profile.csv is the "
                                "settled pile before shaking, the initial pile of model=ndt runs: analyse its "
                                "profiles.csv)");
  }
  const Parameters parameters = choose_parameters(options, profiles.header);
  LabOptions lab_options;
  lab_options.radii_mm = parameters.radii_mm;
  lab_options.flux_window_s = parameters.flux_window_s;
  lab_options.slope_half_window_mm = parameters.slope_half_window_mm;
  lab_options.pattern.detrend = options.detrend == "linear" ? Detrend::linear : Detrend::quadratic;
  const LabAnalysis lab = analyze_laboratory(profiles, lab_options);
  const nlohmann::json summary = summary_json(lab, parameters_json(parameters, options));

  if (!options.out_dir.empty()) {
    fs::create_directories(options.out_dir);
    const auto write = [&](const std::string& name, const std::string& text) {
      std::ofstream file(fs::path(options.out_dir) / name);
      file << text;
      if (!file) throw std::runtime_error("cannot write " + (fs::path(options.out_dir) / name).string());
    };
    write("measurements.csv", measurements_csv(lab.result.measurements));
    write("surface_velocity.csv", pattern_csv(lab));
    write("fits.json", summary.dump(2) + "\n");
  }
  if (options.json) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::cout << parameters_line(parameters, options, profiles.header);
    print_table(lab, std::cout);
  }
  // A c that did not come out, or one that explains less than a constant, is no result.
  const auto& c = lab.result.fits.ndt_bulk_mu_fixed;
  return c.ok && !(c.r_squared < 0) ? kExitOk : kExitFailed;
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
  command->add_option("--r", options->radii_mm,
                      "analysis radii in mm, comma-separated, inside the disk (default: the study's 5, 15, 25, 35 mm "
                      "on its 40 mm disk, scaled to the file's disk_radius_mm)")
      ->delimiter(',');
  command->add_option("--detrend", options->detrend, "pattern-matching detrend: quadratic or linear (the study's)")
      ->check(CLI::IsMember({"quadratic", "linear"}));
  command->add_option("--flux-window", options->flux_window_s, "flux window dt_s in s (default 0.1)")
      ->check(CLI::PositiveNumber);
  command->add_option("--slope-half-window", options->slope_half_window_mm,
                      "slope fit half window in mm (default: the study's 5 mm, scaled down on disks under 40 mm)")
      ->check(CLI::PositiveNumber);
  command->add_flag("--job-parameters", options->job_parameters,
                    "use the analysis parameters a job's profiles.csv carries in its header (radii, flux and slope "
                    "windows), as the job's own analysis did; --r and the window options still override");
  command->callback([options, &exit_code] {
    try {
      exit_code = run_analyze(*options);
    } catch (const std::exception& e) {
      exit_code = report_error("analyze", e);
    }
  });
});

}  // namespace
}  // namespace pileflow::client

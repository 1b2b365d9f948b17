// Speed against error for every fidelity of one scene (issue 5; bench/RESULTS.md).
//
// Scene: a 2D pile at the reference vibration (small-2d with R = 15 mm, 1 s) and a small
// 3D pile (small-3d with R = 7.5 mm, 0.5 s). Fidelities:
//   DEM 2D with dt = t_col/10, /20, /40 at k_n = 1e4, and dt = t_col/20 at k_n = 1e5;
//   DEM 3D at dt = t_col/20;
//   the continuum model (SPEC §10) calibrated from the DEM reference (its pooled c and
//   mu, its ensemble-mean profile at t = 0 as the initial pile) on grids of 20-400 cells;
//   and, in 2D, calibrated on the reference's whole seed-mean h(r, t) instead
//   (core/ndt/calibrate.h, the estimator of pileflow run --calibrate-on profile).
// Reference: 2D DEM at dt = t_col/40, k_n = 1e4 (the finest step at the default stiffness;
// k_n = 1e5 is a different material model, not a refinement), over --reference-seeds
// seeds; 3D block: its own dt = t_col/20 runs.
//
// DEM runs with different dt (or seeds) are different chaotic trajectories, so every
// comparison is at the level of profiles averaged over seeds and of fits:
//   h_l2_mean  relative L2 of h(r, t) over all frames and bins (bins weighted by their
//              measure, dr or r dr; empty bins count as h = 0) between this fidelity's
//              seed-mean profile and the reference's seed-mean profile: the bias;
//   h_l2_run   the same for one run against the reference mean (root mean square over
//              runs; for the reference rows each run against the mean of the others):
//              what one job at this fidelity is expected to be off by, noise included;
//   c, mu      the pooled SPEC §8 free fit over the fidelity's runs; *_err_mean its
//              relative difference to the reference's pooled fit, *_err_run the rms over
//              single runs' fits (leave-one-out reference for the reference rows).
// Reference seeds are disjoint from the others' so that no row shares an initial pile
// with the reference. Times are per run: CPU seconds of this process (what the plan's
// cost model uses; the machine is shared) and wall seconds.
//
//   build/bench_speed_vs_error [--seeds N] [--reference-seeds N] [--csv FILE] [--plot FILE.png] [--smoke]
//                              [--reference-only]   (only the 2D reference and its continuum rows)
//   build/bench_speed_vs_error --replot --csv FILE --plot FILE.png   (the plot of an existing table)
//   build/bench_speed_vs_error --sectors [--sector-radius MM] [--sector-duration S] [--seeds N]
//                              [--reference-seeds N] [--csv FILE]
//     (periodic sectors: small-3d on a disk of MM (default 15) for S lab seconds (default
//      0.5), the whole pile over --reference-seeds seeds as the reference, 180, 90 and 60
//      degree sectors over --seeds seeds each; also the repose slope and v_bar at slope 0.2)
//     The table goes to --csv (default sector_vs_whole.csv), with sector_deg and disk_radius_mm:
//     `pileflow plan` reads it as a sector comparison (docs/plan.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/analysis/lab_file.h"
#include "core/analysis/replicates.h"
#include "core/analysis/simulation.h"
#include "core/job/outputs.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "core/ndt/calibrate.h"
#include "core/ndt/from_spec.h"
#include "core/ndt/solve.h"
#include "core/ndt/transport_law.h"

namespace {

using namespace pileflow;
using Clock = std::chrono::steady_clock;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

struct Timing {
  double cpu_s = 0.0;
  double wall_s = 0.0;
};

class Stopwatch {
 public:
  Stopwatch() : cpu_(std::clock()), wall_(Clock::now()) {}
  Timing elapsed() const {
    return {static_cast<double>(std::clock() - cpu_) / CLOCKS_PER_SEC,
            std::chrono::duration<double>(Clock::now() - wall_).count()};
  }

 private:
  std::clock_t cpu_;
  Clock::time_point wall_;
};

// One run of any model, reduced to what the comparison needs.
struct RunRecord {
  analysis::ProfileSeries series;
  analysis::AnalysisResult analysis;
  Timing timing;
  double grains = 0, steps = 0, settle_s = 0, repose_slope = nan;
};

analysis::ProfileSeries read_profiles(const std::string& csv, const std::string& name) {
  std::istringstream in(csv);
  return analysis::read_lab_profiles(in, name).series;
}

RunRecord run_dem(proto::JobSpec spec) {
  job::validate(spec);
  const Stopwatch watch;
  const job::Output out = job::run(spec, {}, {});
  RunRecord r;
  r.timing = watch.elapsed();
  r.series = read_profiles(out.files.at("profiles.csv"), "profiles.csv");
  r.grains = static_cast<double>(out.result.grains_initial());
  r.steps = static_cast<double>(out.result.steps());
  r.settle_s = out.summary.value("settle_time_s", 0.0);
  r.repose_slope = out.result.repose_slope();
  // Bulk fits only (the velocity profiles give c0 and a, which are not compared here).
  r.analysis = analysis::analyze_simulation(r.series, {}, job::analysis_options(spec, r.repose_slope));
  return r;
}

RunRecord run_ndt(const ndt::Problem& problem, const proto::JobSpec& spec) {
  const Stopwatch watch;
  const ndt::Solution solution = ndt::solve(problem);
  RunRecord r;
  r.series = solution.profiles;
  r.analysis = analysis::analyze_simulation(r.series, {}, job::analysis_options(spec, problem.law.mu));
  r.timing = watch.elapsed();
  r.steps = static_cast<double>(solution.stats.steps);
  r.repose_slope = problem.law.mu;
  return r;
}

// h(r, t) as a frame-by-bin array, empty bins (no grain left) as zero height.
using Field = std::vector<std::vector<double>>;

Field field_of(const analysis::ProfileSeries& s) {
  Field f = s.h_mm;
  for (auto& frame : f)
    for (double& h : frame)
      if (!std::isfinite(h)) h = 0.0;
  return f;
}

Field mean_field(const std::vector<const RunRecord*>& runs) {
  Field mean = field_of(runs.front()->series);
  for (std::size_t k = 1; k < runs.size(); ++k) {
    const Field f = field_of(runs[k]->series);
    if (f.size() != mean.size() || f.front().size() != mean.front().size()) {
      throw std::runtime_error("runs have different frame counts or grids");
    }
    for (std::size_t t = 0; t < f.size(); ++t)
      for (std::size_t i = 0; i < f[t].size(); ++i) mean[t][i] += f[t][i];
  }
  for (auto& frame : mean)
    for (double& h : frame) h /= static_cast<double>(runs.size());
  return mean;
}

// Over the bins at r >= min_r_mm (all by default).
double relative_l2(const Field& run, const Field& reference, const analysis::ProfileGrid& grid, double min_r_mm = 0.0) {
  if (run.size() != reference.size() || run.front().size() != reference.front().size()) {
    throw std::runtime_error("run and reference differ in frames or bins");
  }
  double difference = 0.0, norm = 0.0;
  for (std::size_t t = 0; t < reference.size(); ++t) {
    for (std::size_t i = 0; i < reference[t].size(); ++i) {
      if (grid.r(i) < min_r_mm) continue;
      const double w = grid.geometry == analysis::Geometry::planar ? 1.0 : grid.r(i);
      difference += w * (run[t][i] - reference[t][i]) * (run[t][i] - reference[t][i]);
      norm += w * reference[t][i] * reference[t][i];
    }
  }
  return std::sqrt(difference / norm);
}

double parameter(const analysis::FitResult& fit, const std::string& name) {
  const auto* p = fit.ok ? fit.parameter(name) : nullptr;
  return p != nullptr ? p->value : nan;
}

struct PooledLaw {
  double c = nan, mu = nan;
  bool mu_fixed = false;  // the free fit failed; c with mu = the repose slope
};

// The free fit (SPEC §8, simulation), or c with mu fixed to the repose slope when the
// free fit fails (as --calibrated-from does).
PooledLaw law_of(const analysis::FitSet& fits, double repose_slope) {
  const PooledLaw free{parameter(fits.ndt_bulk, "c"), parameter(fits.ndt_bulk, "mu"), false};
  if (std::isfinite(free.c) && std::isfinite(free.mu)) return free;
  return {parameter(fits.ndt_bulk_mu_fixed, "c"), repose_slope, true};
}

PooledLaw pooled_law(const std::vector<const RunRecord*>& runs, const proto::JobSpec& spec) {
  std::vector<analysis::AnalysisResult> analyses;
  double repose = 0.0;
  for (const RunRecord* r : runs) {
    analyses.push_back(r->analysis);
    repose += r->repose_slope / static_cast<double>(runs.size());
  }
  analysis::FitOptions options;
  options.v_vib_mm_s = spec.amplitude_mm() * 2.0 * M_PI * spec.frequency_hz();
  options.repose_slope = repose;
  options.min_h_mm = 2.0 * spec.grain_diameter_mm();
  const analysis::ReplicateSummary summary = analysis::combine_replicates(analyses, options);
  return law_of(summary.pooled, repose);
}

bool usable(const PooledLaw& law) { return law.c > 0.0 && law.mu > 0.0; }

// Errors compare like with like. A mu-fixed fit's c belongs to another mu than a free
// fit's, so c is compared only between two fits of the same kind; its mu is the repose
// slope, not a fitted mu, so mu only between two free fits. Otherwise: not measured (NaN).
double c_error(const PooledLaw& law, const PooledLaw& reference) {
  if (law.mu_fixed != reference.mu_fixed) return nan;
  return std::abs(law.c - reference.c) / reference.c;
}

double mu_error(const PooledLaw& law, const PooledLaw& reference) {
  if (law.mu_fixed || reference.mu_fixed) return nan;
  return std::abs(law.mu - reference.mu) / reference.mu;
}

double rms(const std::vector<double>& values) {
  double sum = 0.0;
  std::size_t n = 0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    sum += v * v;
    ++n;
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : nan;
}

struct Row {
  std::string label;
  std::string model;
  unsigned dimension = 2;
  double dt_fraction = nan, stiffness_kn = nan;
  unsigned cells = 0;
  double ndt_dt_ms = nan;
  std::string initial;  // NDT: t0 (reference mean at t = 0) or settled
  std::string calibration;  // NDT: points (pooled SPEC §8 fit) or profile (fit to the whole h(r, t))
  std::vector<RunRecord> runs;
  // results
  double h_l2_mean = nan, h_l2_run = nan, c = nan, mu = nan;
  bool mu_fixed = false;  // the pooled free fit failed: c with mu fixed to the repose slope
  double c_err_mean = nan, mu_err_mean = nan, c_err_run = nan, mu_err_run = nan;
  // --sectors: the wedge (0: the whole pile) and the disk of the comparison.
  double sector_deg = nan, disk_radius_mm = nan;

  double mean(double RunRecord::*member) const {
    double s = 0.0;
    for (const auto& r : runs) s += r.*member;
    return s / static_cast<double>(runs.size());
  }
  double mean_cpu() const {
    double s = 0.0;
    for (const auto& r : runs) s += r.timing.cpu_s;
    return s / static_cast<double>(runs.size());
  }
  double mean_wall() const {
    double s = 0.0;
    for (const auto& r : runs) s += r.timing.wall_s;
    return s / static_cast<double>(runs.size());
  }
};

std::vector<const RunRecord*> pointers(const std::vector<RunRecord>& runs, std::size_t except = SIZE_MAX) {
  std::vector<const RunRecord*> out;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (i != except) out.push_back(&runs[i]);
  return out;
}

// Fills the row's errors against the reference row (which may be the row itself); h(r, t)
// over r >= min_r_mm.
void compare(Row& row, const Row& reference, const proto::JobSpec& spec, double min_r_mm = 0.0) {
  const analysis::ProfileGrid& grid = reference.runs.front().series.grid;
  const bool self = &row == &reference;
  const Field ref_mean = mean_field(pointers(reference.runs));
  const PooledLaw ref_law = pooled_law(pointers(reference.runs), spec);
  const PooledLaw law = pooled_law(pointers(row.runs), spec);
  row.c = law.c;
  row.mu = law.mu;
  row.mu_fixed = law.mu_fixed;
  row.h_l2_mean = self ? 0.0 : relative_l2(mean_field(pointers(row.runs)), ref_mean, grid, min_r_mm);
  row.c_err_mean = c_error(law, ref_law);
  row.mu_err_mean = mu_error(law, ref_law);
  std::vector<double> h_errors, c_errors, mu_errors;
  for (std::size_t k = 0; k < row.runs.size(); ++k) {
    const RunRecord& run = row.runs[k];
    Field against = ref_mean;
    PooledLaw against_law = ref_law;
    if (self) {
      if (row.runs.size() < 2) continue;
      against = mean_field(pointers(reference.runs, k));
      against_law = pooled_law(pointers(reference.runs, k), spec);
    }
    h_errors.push_back(relative_l2(field_of(run.series), against, grid, min_r_mm));
    const PooledLaw own = law_of(run.analysis.fits, run.repose_slope);
    c_errors.push_back(c_error(own, against_law));
    mu_errors.push_back(mu_error(own, against_law));
  }
  row.h_l2_run = rms(h_errors);
  row.c_err_run = rms(c_errors);
  row.mu_err_run = rms(mu_errors);
}

// --smoke shrinks both piles to check the benchmark itself in a minute.
proto::JobSpec scene_2d(bool smoke) {
  proto::JobSpec s = job::preset("small-2d");
  job::set_field(s, "disk_radius_mm", smoke ? "7.5" : "15");
  job::set_field(s, "slope_half_window_mm", smoke ? "1.5" : "3");
  job::set_field(s, "duration_s", smoke ? "0.5" : "1");
  return s;
}

proto::JobSpec scene_3d(bool smoke) {
  proto::JobSpec s = job::preset("small-3d");
  job::set_field(s, "disk_radius_mm", smoke ? "4" : "7.5");
  job::set_field(s, "slope_half_window_mm", "1.5");
  job::set_field(s, "duration_s", smoke ? "0.3" : "0.5");
  return s;
}

Row dem_row(const proto::JobSpec& scene, double dt_fraction, double kn, unsigned first_seed, unsigned seeds,
            double sector_deg = 0.0) {
  Row row;
  row.model = "dem";
  row.dimension = scene.dimension();
  row.dt_fraction = dt_fraction;
  row.stiffness_kn = kn;
  char label[96];
  std::snprintf(label, sizeof label, "dem %uD dt=t_col/%g kn=1e%.0f", scene.dimension(), dt_fraction, std::log10(kn));
  row.label = label;
  if (sector_deg != 0.0) row.label += " sector " + std::to_string(static_cast<int>(sector_deg)) + " deg";
  for (unsigned seed = first_seed; seed < first_seed + seeds; ++seed) {
    proto::JobSpec spec = scene;
    spec.set_dt_fraction(dt_fraction);
    spec.set_stiffness_kn(kn);
    spec.set_seed(seed);
    spec.set_sector_deg(sector_deg);
    std::fprintf(stderr, "  %s seed %u ...", row.label.c_str(), seed);
    row.runs.push_back(run_dem(spec));
    std::fprintf(stderr, " %.1f s cpu, %.1f s wall\n", row.runs.back().timing.cpu_s, row.runs.back().timing.wall_s);
  }
  return row;
}

// The continuum model on the scene's disk with this law, from the reference's profile.
proto::JobSpec continuum_spec(const proto::JobSpec& scene, double c, double mu, unsigned cells) {
  proto::JobSpec spec = scene;
  spec.set_model(proto::MODEL_NDT);
  spec.set_ndt_c(c);
  spec.set_ndt_mu(mu);
  spec.set_ndt_cells(cells);
  spec.set_ndt_initial("job:reference");
  job::validate(spec);
  return spec;
}

// The continuum model calibrated from the reference rows: pooled c and mu, and the
// seed-mean profile at t = 0 (or the seed-mean settled profile) as the initial pile.
Row ndt_row(const proto::JobSpec& scene, const PooledLaw& law, const ndt::SampledProfile& initial,
            const std::string& initial_name, unsigned cells, double dt_ms, const std::string& calibration = "points",
            const std::string& label_tail = "") {
  const proto::JobSpec spec = continuum_spec(scene, law.c, law.mu, cells);
  ndt::Problem problem = ndt::problem_from_spec(spec, &initial);
  problem.max_time_step_s = dt_ms * 1e-3;
  Row row;
  row.model = "ndt";
  row.dimension = scene.dimension();
  row.cells = cells;
  row.ndt_dt_ms = dt_ms;
  row.initial = initial_name;
  row.calibration = calibration;
  char label[160];
  std::snprintf(label, sizeof label, "ndt %uD %u cells dt=%gms%s%s%s", scene.dimension(), cells, dt_ms,
                initial_name == "t0" ? "" : " from settled", calibration == "profile" ? " profile-calibrated" : "",
                label_tail.c_str());
  row.label = label;
  // Repeat short runs so the timing is not one clock tick.
  RunRecord best = run_ndt(problem, spec);
  for (int k = 0; k < 4; ++k) {
    RunRecord again = run_ndt(problem, spec);
    if (again.timing.cpu_s < best.timing.cpu_s) best = std::move(again);
  }
  best.grains = 0;
  row.runs.push_back(std::move(best));
  return row;
}

// The continuum model fitted to the reference's seed-mean h(r, t) (all frames, empty bins
// as h = 0, the measure the table's h L2 uses; bins within edge_mm of the disk edge left
// out), from the pooled point fit. A fit that ends with mu at its upper bound is kept, and
// says so in `bound`: that is the best the law does on these profiles.
struct ProfileLaw {
  PooledLaw law;
  bool at_bound = false;
};

std::optional<ProfileLaw> profile_law(const proto::JobSpec& scene, const Row& reference, const PooledLaw& start,
                                      const ndt::SampledProfile& initial, unsigned cells, double edge_mm) {
  analysis::ProfileSeries mean;
  mean.grid = reference.runs.front().series.grid;
  mean.t_s = reference.runs.front().series.t_s;
  mean.h_mm = mean_field(pointers(reference.runs));
  const proto::JobSpec spec = continuum_spec(scene, start.c, start.mu, cells);
  const ndt::Problem problem = ndt::problem_from_spec(spec, &initial);
  ndt::ProfileFitOptions options;
  options.empty_bins = ndt::ProfileFitOptions::EmptyBins::bare_floor;
  options.edge_exclusion_mm = edge_mm;
  const Stopwatch watch;
  const ndt::ProfileFit fit = ndt::fit_profile(mean, problem, options);
  const Timing t = watch.elapsed();
  const ndt::ProfileFit points = ndt::profile_misfit(mean, problem, options);
  std::printf("# profile fit (%u cells, outer %g mm left out, %zu heights, %zu model runs, %.2f s CPU): c = %.4f +- "
              "%.4f, mu = %.4f +- %.4f, correlation %.3f, misfit %.4f (point fit c = %.4f, mu = %.4f: %.4f); %s\n",
              cells, edge_mm, fit.points, fit.solves, t.cpu_s, fit.c, fit.c_err, fit.mu, fit.mu_err, fit.correlation,
              fit.relative_l2, start.c, start.mu, points.relative_l2, fit.ok ? "ok" : fit.note.c_str());
  std::printf("# profile fit misfit by time (t s: relative L2):");
  for (std::size_t k = 0; k < fit.by_time.size(); k += 5) {
    std::printf(" %.2f: %.3f", fit.by_time[k].position, fit.by_time[k].relative_l2);
  }
  std::printf("\n# profile fit misfit by radius (r mm: relative L2):");
  for (std::size_t i = 0; i < fit.by_radius.size(); i += 3) {
    std::printf(" %.2f: %.3f", fit.by_radius[i].position, fit.by_radius[i].relative_l2);
  }
  std::printf("\n");
  const bool at_bound = fit.mu > options.mu_max * (1.0 - 1e-3);
  if (!fit.ok && !at_bound) return std::nullopt;
  return ProfileLaw{{fit.c, fit.mu, false}, at_bound};
}

ndt::SampledProfile mean_profile_at(const Row& reference, std::size_t frame) {
  const Field mean = mean_field(pointers(reference.runs));
  ndt::SampledProfile p;
  p.grid = reference.runs.front().series.grid;
  p.h_mm = mean.at(frame);
  return p;
}

std::string csv_number(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void write_csv(const std::string& path, const std::vector<Row>& rows) {
  std::ofstream out(path);
  out << "# bench_speed_vs_error: per-run means; errors relative, against the reference of the row's dimension\n";
  out << "label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,"
         "cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run,calibration,"
         "sector_deg,disk_radius_mm,mu_fixed\n";
  for (const Row& r : rows) {
    out << r.label << ',' << r.model << ',' << r.dimension << ',' << csv_number(r.dt_fraction) << ','
        << csv_number(r.stiffness_kn) << ',' << (r.cells ? std::to_string(r.cells) : "") << ','
        << csv_number(r.ndt_dt_ms) << ',' << r.initial << ',' << r.runs.size() << ','
        << csv_number(r.mean(&RunRecord::grains)) << ',' << csv_number(r.mean(&RunRecord::steps)) << ','
        << csv_number(r.mean(&RunRecord::settle_s)) << ',' << csv_number(r.mean_cpu()) << ','
        << csv_number(r.mean_wall()) << ',' << csv_number(r.h_l2_mean) << ',' << csv_number(r.h_l2_run) << ','
        << csv_number(r.c) << ',' << csv_number(r.mu) << ',' << csv_number(r.c_err_mean) << ','
        << csv_number(r.mu_err_mean) << ',' << csv_number(r.c_err_run) << ',' << csv_number(r.mu_err_run)
        << ',' << r.calibration << ',' << csv_number(r.sector_deg) << ',' << csv_number(r.disk_radius_mm) << ','
        << (r.mu_fixed ? "1" : "") << '\n';
  }
  if (!out) throw std::runtime_error("cannot write " + path);
}

// Wall time against error: one point per row, CPU seconds per run on x.
void write_plot(const std::string& png, const std::string& csv) {
  const std::string script = (std::filesystem::temp_directory_path() / "bench_speed_vs_error.gp").string();
  std::ofstream gp(script);
  gp << "set terminal pngcairo size 1000,650 font ',10'\n"
     << "set output '" << png << "'\n"
     << "set datafile separator ','\n"
     << "set logscale xy\nset grid\nset termoption noenhanced\nset yrange [0.01:2]\nset xrange [1e-4:300]\n"
     << "set xlabel 'CPU time per run (s, one core)'\n"
     << "set ylabel 'relative error against the reference'\n"
     << "set title 'Speed against error (2D pile R = 15 mm, 1 s; 3D pile R = 7.5 mm, 0.5 s)'\n"
     << "set key outside right\n"
     << "plot '" << csv << "' using (strcol(2) eq 'dem' && $3 == 2 ? $13 : 1/0):16 with points pt 7 ps 1.5 title 'DEM 2D: h(r,t), one run', \\\n"
     << "     '' using (strcol(2) eq 'dem' && $3 == 2 ? $13 : 1/0):21 with points pt 5 ps 1.2 title 'DEM 2D: c, one run', \\\n"
     << "     '' using (strcol(2) eq 'dem' && $3 == 2 ? $13 : 1/0):16:(sprintf('t_col/%d, kn %.0e', $4, $5)) with labels rotate by -35 left offset 0.6,-0.4 font ',8' notitle, \\\n"
     << "     '' using (strcol(2) eq 'ndt' && $3 == 2 && strcol(8) eq 't0' && $7 == 5 && strcol(23) ne 'profile' ? $13 : 1/0):16 with linespoints pt 9 ps 1.3 title 'NDT 2D (20-400 cells): h(r,t)', \\\n"
     << "     '' using (strcol(2) eq 'ndt' && $3 == 2 && strcol(23) eq 'profile' ? $13 : 1/0):16 with points pt 13 ps 1.5 title 'NDT 2D calibrated on h(r,t): h(r,t)', \\\n"
     << "     '' using (strcol(2) eq 'dem' && $3 == 3 ? $13 : 1/0):16 with points pt 6 ps 1.5 title 'DEM 3D: h(r,t), one run', \\\n"
     << "     '' using (strcol(2) eq 'ndt' && $3 == 3 && $7 == 5 ? $13 : 1/0):16 with linespoints pt 8 ps 1.3 title 'NDT 3D (20-400 cells): h(r,t)'\n";
  gp.close();
  const std::string command = "gnuplot '" + script + "'";
  if (std::system(command.c_str()) != 0) std::fprintf(stderr, "gnuplot failed on %s\n", script.c_str());
}

void print_table(const std::vector<Row>& rows) {
  std::printf("| fidelity | runs | grains | steps | CPU s/run | wall s/run | h L2 (mean) | h L2 (one run) | c | mu "
              "| c err (pooled) | mu err (pooled) | c err (one run) | mu err (one run) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows) {
    // A mu-fixed fit's mu is the repose slope it was given, in brackets.
    char mu[32];
    std::snprintf(mu, sizeof mu, "%s%.4f%s", r.mu_fixed ? "(" : "", r.mu, r.mu_fixed ? ")" : "");
    std::printf("| %s | %zu | %.0f | %.0f | %.4g | %.4g | %.3f | %.3f | %.4f | %s | %.3f | %.3f | %.3f | %.3f |\n",
                r.label.c_str(), r.runs.size(), r.mean(&RunRecord::grains), r.mean(&RunRecord::steps), r.mean_cpu(),
                r.mean_wall(), r.h_l2_mean, r.h_l2_run, r.c, mu, r.c_err_mean, r.mu_err_mean, r.c_err_run,
                r.mu_err_run);
  }
}

// Periodic sectors against the whole pile (--sectors): the comparison of every row with the
// reference, plus the repose slope (mean and seed sd) and v_bar at slope 0.2 from each
// row's pooled fit.
void print_sector_table(const std::vector<Row>& rows, const proto::JobSpec& scene) {
  std::printf("| fidelity | runs | grains | wall s/run | CPU s/run | repose slope | h L2 (mean) | h L2 (one run) | c | mu "
              "| v_bar(0.2) mm/s | c err (pooled) | mu err (pooled) | c err (one run) | mu err (one run) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& r : rows) {
    double mean = 0.0, square = 0.0;
    for (const auto& run : r.runs) mean += run.repose_slope / static_cast<double>(r.runs.size());
    for (const auto& run : r.runs) square += (run.repose_slope - mean) * (run.repose_slope - mean);
    const double sd = r.runs.size() > 1 ? std::sqrt(square / static_cast<double>(r.runs.size() - 1)) : nan;
    ndt::TransportLaw law;
    law.c = r.c;
    law.mu = r.mu;
    law.v_vib_mm_s = job::v_vib_mm_s(scene);
    const double v_bar = r.c > 0.0 && r.mu > 0.2 ? law.velocity(0.2) : nan;
    std::printf("| %s | %zu | %.0f | %.4g | %.4g | %.3f ± %.3f | %.3f | %.3f | %.4f | %.4f | %.3g | %.3f | %.3f | %.3f | %.3f |\n",
                r.label.c_str(), r.runs.size(), r.mean(&RunRecord::grains), r.mean_wall(), r.mean_cpu(), mean, sd,
                r.h_l2_mean, r.h_l2_run, r.c, r.mu, v_bar, r.c_err_mean, r.mu_err_mean, r.c_err_run, r.mu_err_run);
  }
}

}  // namespace

int main(int argc, char** argv) try {
  unsigned seeds = 2, reference_seeds = 3;
  std::string csv_path = "speed_vs_error.csv", plot_path;
  bool smoke = false, replot = false, reference_only = false, sectors = false, csv_given = false;
  double sector_radius_mm = 15.0, sector_duration_s = 0.5;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(flag + " needs a value");
      return argv[++i];
    };
    if (flag == "--seeds") {
      seeds = static_cast<unsigned>(std::stoul(value()));
    } else if (flag == "--reference-seeds") {
      reference_seeds = static_cast<unsigned>(std::stoul(value()));
    } else if (flag == "--csv") {
      csv_path = value();
      csv_given = true;
    } else if (flag == "--plot") {
      plot_path = value();
    } else if (flag == "--smoke") {
      smoke = true;
    } else if (flag == "--replot") {
      replot = true;
    } else if (flag == "--reference-only") {
      reference_only = true;
    } else if (flag == "--sectors") {
      sectors = true;
    } else if (flag == "--sector-radius") {
      sector_radius_mm = std::stod(value());
    } else if (flag == "--sector-duration") {
      sector_duration_s = std::stod(value());
    } else {
      throw std::invalid_argument("unknown option " + flag +
                                  " (use --seeds N, --reference-seeds N, --csv FILE, --plot FILE.png, --smoke, --replot, "
                                  "--reference-only, --sectors, --sector-radius MM, --sector-duration S)");
    }
  }
  if (replot) {
    write_plot(plot_path.empty() ? "speed_vs_error.png" : plot_path, csv_path);
    return 0;
  }
  if (seeds < 1 || reference_seeds < 2) throw std::invalid_argument("need --seeds >= 1, --reference-seeds >= 2");
  const Stopwatch total;
  std::vector<Row> rows;
  constexpr unsigned kReferenceFirstSeed = 101;

  if (sectors) {
    constexpr double kSectorAngles[] = {180.0, 90.0, 60.0};
    if (!csv_given) csv_path = "sector_vs_whole.csv";
    proto::JobSpec scene = scene_3d(false);
    scene.set_disk_radius_mm(sector_radius_mm);
    scene.set_duration_s(sector_duration_s);
    scene.set_slope_half_window_mm(0.2 * sector_radius_mm);
    std::fprintf(stderr, "3D DEM (R = %g mm, %g s): the whole pile and periodic sectors\n", sector_radius_mm,
                 sector_duration_s);
    rows.push_back(dem_row(scene, 20, 1e4, kReferenceFirstSeed, reference_seeds));
    for (double degrees : kSectorAngles) rows.push_back(dem_row(scene, 20, 1e4, 1, seeds, degrees));
    // h(r, t) where every sector has grains: outside the largest post (60 degrees) and one
    // grain beyond it; then, on its own, the band next to the post.
    proto::JobSpec widest = scene;
    widest.set_sector_deg(60);
    const double outside_mm = job::sector_post_radius_mm(widest) + scene.grain_diameter_mm();
    for (Row& row : rows) compare(row, rows.front(), scene, outside_mm);
    for (std::size_t k = 0; k < rows.size(); ++k) {
      rows[k].sector_deg = k == 0 ? 0.0 : kSectorAngles[k - 1];
      rows[k].disk_radius_mm = sector_radius_mm;
    }
    std::printf("# periodic sectors against the whole pile: small-3d on R = %g mm, %g s (reference: the whole pile, "
                "%u seeds; each sector %u seeds); h L2 over r >= %.2f mm\n",
                sector_radius_mm, sector_duration_s, reference_seeds, seeds, outside_mm);
    print_sector_table(rows, scene);
    // Next to the post: the seed-mean h over all frames in each bin up to outside_mm + 2 mm,
    // sector against the whole pile.
    const analysis::ProfileGrid& grid = rows.front().runs.front().series.grid;
    const Field whole = mean_field(pointers(rows.front().runs));
    std::printf("\n# near the axis: time-mean of the seed-mean h (mm) per bin\n| r mm | whole pile |");
    for (std::size_t k = 1; k < rows.size(); ++k) std::printf(" %s |", rows[k].label.substr(rows[k].label.find("sector")).c_str());
    std::printf("\n|---|---|");
    for (std::size_t k = 1; k < rows.size(); ++k) std::printf("---|");
    std::printf("\n");
    for (std::size_t i = 0; i < grid.size && grid.r(i) <= outside_mm + 2.0; ++i) {
      const auto time_mean = [&](const Field& f) {
        double sum = 0.0;
        for (const auto& frame : f) sum += frame[i];
        return sum / static_cast<double>(f.size());
      };
      std::printf("| %.2f | %.3f |", grid.r(i), time_mean(whole));
      for (std::size_t k = 1; k < rows.size(); ++k) std::printf(" %.3f |", time_mean(mean_field(pointers(rows[k].runs))));
      std::printf("\n");
    }
    write_csv(csv_path, rows);
    const Timing t = total.elapsed();
    std::printf("# whole benchmark: %.0f s CPU, %.0f s wall\n", t.cpu_s, t.wall_s);
    return 0;
  }

  // 2D block.
  const proto::JobSpec s2 = scene_2d(smoke);
  std::fprintf(stderr, "2D DEM (R = %g mm, %g s)\n", s2.disk_radius_mm(), s2.duration_s());
  rows.push_back(dem_row(s2, 40, 1e4, kReferenceFirstSeed, reference_seeds));
  const std::size_t ref2 = 0;
  if (!reference_only) {
    rows.push_back(dem_row(s2, 20, 1e4, 1, seeds));
    rows.push_back(dem_row(s2, 10, 1e4, 1, seeds));
    rows.push_back(dem_row(s2, 20, 1e5, 1, seeds));
  }
  const PooledLaw law2 = pooled_law(pointers(rows[ref2].runs), s2);
  std::fprintf(stderr, "2D reference pooled fit: c = %.4f, mu = %.4f%s\n", law2.c, law2.mu,
               law2.mu_fixed ? " (free fit failed: mu fixed to the repose slope)" : "");
  if (usable(law2)) {
    const ndt::SampledProfile start2 = mean_profile_at(rows[ref2], 0);
    for (unsigned cells : {20u, 40u, 80u, 160u, 400u}) rows.push_back(ndt_row(s2, law2, start2, "t0", cells, 5.0));
    rows.push_back(ndt_row(s2, law2, start2, "t0", 160, 1.25));
    for (double edge_mm : {0.0, 1.5}) {
      if (const auto fitted = profile_law(s2, rows[ref2], law2, start2, 80, edge_mm)) {
        char tail[96];
        std::snprintf(tail, sizeof tail, "%s%s", edge_mm > 0 ? " (outer 1.5 mm left out of the fit)" : "",
                      fitted->at_bound ? " (mu at its bound 2)" : "");
        rows.push_back(ndt_row(s2, fitted->law, start2, "t0", 80, 5.0, "profile", tail));
      }
    }
  } else {
    std::fprintf(stderr, "2D reference gave no usable c and mu: no continuum rows\n");
  }

  // 3D block: its own reference (dt = t_col/20).
  const proto::JobSpec s3 = scene_3d(smoke);
  if (reference_only) {
    for (Row& row : rows) compare(row, rows[ref2], s2);
    print_table(rows);
    write_csv(csv_path, rows);
    std::printf("# table written to %s\n", csv_path.c_str());
    return 0;
  }
  std::fprintf(stderr, "3D DEM (R = %g mm, %g s)\n", s3.disk_radius_mm(), s3.duration_s());
  rows.push_back(dem_row(s3, 20, 1e4, kReferenceFirstSeed, reference_seeds > 2 ? 2 : reference_seeds));
  const std::size_t ref3 = rows.size() - 1;
  const PooledLaw law3 = pooled_law(pointers(rows[ref3].runs), s3);
  std::fprintf(stderr, "3D reference pooled fit: c = %.4f, mu = %.4f%s\n", law3.c, law3.mu,
               law3.mu_fixed ? " (free fit failed: mu fixed to the repose slope)" : "");
  if (usable(law3)) {
    const ndt::SampledProfile start3 = mean_profile_at(rows[ref3], 0);
    for (unsigned cells : {20u, 80u, 400u}) rows.push_back(ndt_row(s3, law3, start3, "t0", cells, 5.0));
  }

  for (Row& row : rows) compare(row, row.dimension == 2 ? rows[ref2] : rows[ref3], row.dimension == 2 ? s2 : s3);

  std::printf("# speed against error: 2D pile R = %g mm, %g s (reference: DEM dt = t_col/40, k_n = 1e4, %u seeds); "
              "3D pile R = %g mm, %g s (reference: its DEM dt = t_col/20 runs)\n",
              s2.disk_radius_mm(), s2.duration_s(), reference_seeds, s3.disk_radius_mm(), s3.duration_s());
  std::printf("# 2D reference pooled c = %.4f, mu = %.4f%s; 3D pooled c = %.4f, mu = %.4f%s "
              "(3D against 2D: c %+.1f %%, mu %+.1f %%)\n",
              law2.c, law2.mu, law2.mu_fixed ? " (mu fixed)" : "", law3.c, law3.mu, law3.mu_fixed ? " (mu fixed)" : "",
              100.0 * (law3.c - law2.c) / law2.c, 100.0 * (law3.mu - law2.mu) / law2.mu);
  print_table(rows);
  write_csv(csv_path, rows);
  std::printf("# table written to %s\n", csv_path.c_str());
  if (!plot_path.empty()) {
    write_plot(plot_path, csv_path);
    std::printf("# plot written to %s\n", plot_path.c_str());
  }
  const Timing t = total.elapsed();
  std::printf("# whole benchmark: %.0f s CPU, %.0f s wall\n", t.cpu_s, t.wall_s);
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_speed_vs_error: " << e.what() << "\n";
  return 1;
}

#pragma once
// Tables across conditions by the study's protocol (docs/analysis.md, "Tables across
// conditions"): the points of all jobs of a group fitted together; mu either shared by
// every group (one free fit over all of them, as the study found mu once), the group's
// mean repose slope, or a given value; then c, c_0 and a per group with that mu, each with
// the fit's standard error and a bootstrap over the group's jobs (whole jobs resampled).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/analysis/fits.h"

namespace pileflow::analysis {

// One job's measured points.
struct JobPoints {
  std::int64_t job_id = 0;
  double v_vib_mm_s = std::numeric_limits<double>::quiet_NaN();
  double repose_slope = std::numeric_limits<double>::quiet_NaN();
  std::vector<TransportPoint> bulk;     // v_bar against the slope
  std::vector<TransportPoint> surface;  // v_t0 against the slope
  std::vector<LayerPoint> layer;        // h_s / h against the slope
};

struct StudyGroup {
  std::string key;  // the group's fields, e.g. "restitution=0.8 amplitude_mm=0.04"
  std::vector<JobPoints> jobs;
};

enum class MuMode { pooled, repose, fixed };
const char* to_string(MuMode mode);

struct StudyOptions {
  MuMode mu_mode = MuMode::pooled;
  double mu_value = std::numeric_limits<double>::quiet_NaN();  // MuMode::fixed
  double reference_slope = 0.2;  // where v_bar_ref is reported
  double min_h_mm = 0.0;         // thinner points are refused (as in the per-job fits)
  std::size_t bootstrap_samples = 200;  // 0: no bootstrap
  std::uint64_t seed = 1;        // of the bootstrap's resampling
};

struct Estimate {
  double value = std::numeric_limits<double>::quiet_NaN();
  double err = std::numeric_limits<double>::quiet_NaN();            // the fit's standard error
  double err_bootstrap = std::numeric_limits<double>::quiet_NaN();  // sd over job resamples
};

struct StudyRow {
  std::string key;
  std::size_t n_jobs = 0;
  std::size_t n_points = 0;  // bulk points admitted to the group's c fit
  double mu = std::numeric_limits<double>::quiet_NaN();  // the mu its c, c0 and v_bar_ref use
  Estimate c, c0, a, v_bar_ref;
  Estimate mu_free;  // the group's own free fit of c and mu
  double c_mu_correlation = std::numeric_limits<double>::quiet_NaN();  // of that free fit
  double v_vib_mm_s = std::numeric_limits<double>::quiet_NaN();  // mean over its jobs
  std::string note;  // what is missing and why
};

struct StudyTable {
  MuMode mu_mode = MuMode::pooled;
  Estimate mu;  // pooled: the shared fit; fixed: the value (no errors); repose: per row
  double reference_slope = 0.2;
  std::vector<StudyRow> rows;
  std::string note;  // for the whole table (an empty selection, a failed shared fit)
};

// Velocities of a group's jobs are scaled to the group's mean v_vib before fitting (the
// law is proportional to v_vib), so jobs of different amplitudes can share a group.
StudyTable study_table(const std::vector<StudyGroup>& groups, const StudyOptions& options);

// The shared-mu fit: v = c_g v_vib s / (mu^2 - s^2) with one mu and one c per group,
// least squares over every admitted bulk point, mu above the steepest of them.
struct SharedMuFit {
  bool ok = false;
  std::string note;
  double mu = std::numeric_limits<double>::quiet_NaN();
  double mu_err = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> c, c_err;           // per group
  std::vector<double> c_mu_covariance;    // per group: cov(c_g, mu), for v_bar_ref
  std::vector<std::size_t> points;        // admitted points per group
};
// groups[g]: points with velocities already scaled to v_vib[g].
SharedMuFit fit_shared_mu(const std::vector<std::vector<TransportPoint>>& groups, const std::vector<double>& v_vib,
                          double min_h_mm);

}  // namespace pileflow::analysis

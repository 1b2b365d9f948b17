#pragma once
// `pileflow run --calibrated-from SOURCE`: the continuum model's c and mu (and, for
// ndt_initial = job:..., its initial pile) taken from a finished DEM job. SOURCE is a
// directory written by `pileflow run --out DIR` or the numeric id of a job in pileflowd.
// Two estimators (--calibrate-on): "profile", the continuum model fitted to the job's whole
// h(r, t) (core/ndt/calibrate.h), and "points", the job's own SPEC §8 fit of v_bar against
// slope (docs/ndt.md compares them).
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "client/connection.h"
#include "core/ndt/calibrate.h"
#include "core/ndt/problem.h"
#include "pileflow.pb.h"

namespace pileflow::client {

enum class CalibrationEstimator { profile, points };

// "profile" or "points"; throws std::invalid_argument naming --calibrate-on otherwise.
CalibrationEstimator parse_estimator(const std::string& name);
const char* to_string(CalibrationEstimator estimator);

struct CalibrationOptions {
  CalibrationEstimator estimator = CalibrationEstimator::points;
  std::size_t cells = 400;  // the continuum model's cells in the profile fit (the run's ndt_cells)
  double edge_exclusion_mm = 0.0;  // the profile fit leaves out bins this close to the disk edge
};

struct Calibration {
  std::string source;   // the directory, or "job <id>"
  CalibrationEstimator estimator = CalibrationEstimator::points;
  double c = 0.0;
  double mu = 0.0;
  // Which fit gave them: "profile" (the whole h(r, t)), "ndt_bulk" or "ndt_bulk_mu_fixed".
  std::string fit;
  std::uint32_t dimension = 0;
  double v_vib_mm_s = 0.0;  // of the source job
  std::optional<ndt::SampledProfile> settled_profile;
  // The point fit's c and mu (either estimator; fit name in points_fit, empty when the job
  // gave none), and, with the profile estimator, the profile fit and the misfit of the
  // point fit's c and mu on the same profiles.
  double points_c = 0.0, points_mu = 0.0;
  std::string points_fit;
  std::optional<ndt::ProfileFit> profile_fit;
  std::optional<ndt::ProfileFit> points_misfit;
};

// From a job's files: summary.json (model, dimension, fits, repose_slope), profiles.csv
// (needed by the profile estimator) and, when present, settled_profile.csv. The point
// estimator takes the free fit (c, mu) when it converged, otherwise the mu-fixed fit with
// mu = the repose slope, as SPEC §8 does for laboratory data. The profile estimator starts
// from those (or c = 0.1, mu = the repose slope) and fits the model, run from the job's
// profile at t = 0, to all its frames; empty bins count as bare floor (h = 0), bins within
// edge_exclusion_mm of the disk edge are left out.
// Throws std::invalid_argument with a message naming the source when the job is not a
// DEM job, gave no fit, lacks profiles.csv, or the profile fit failed (with its reason).
Calibration calibration_from_files(const std::map<std::string, std::string>& files, const std::string& source,
                                   const CalibrationOptions& options = {});

// A `pileflow run --out DIR` directory.
Calibration calibration_from_directory(const std::string& dir, const CalibrationOptions& options = {});

// A job stored by pileflowd (its exported files; the job must have succeeded).
Calibration calibration_from_daemon(std::int64_t id, const ConnectionOptions& connection,
                                    const CalibrationOptions& options = {});

// An existing directory, else an all-digit id (asked of the daemon).
Calibration load_calibration(const std::string& source, const ConnectionOptions& connection,
                             const CalibrationOptions& options = {});

// Sets model = ndt, ndt_c and ndt_mu. Throws std::invalid_argument when the source's
// dimension differs from the spec's (c and mu of a planar pile are not those of a cone).
void apply_calibration(const Calibration& calibration, proto::JobSpec& spec);

}  // namespace pileflow::client

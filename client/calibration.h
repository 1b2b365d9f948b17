#pragma once
// `pileflow run --calibrated-from SOURCE`: the continuum model's c and mu (and, for
// ndt_initial = job:..., its initial pile) taken from a finished DEM job. SOURCE is a
// directory written by `pileflow run --out DIR` or the numeric id of a job in pileflowd.
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "client/connection.h"
#include "core/ndt/problem.h"
#include "pileflow.pb.h"

namespace pileflow::client {

struct Calibration {
  std::string source;   // the directory, or "job <id>"
  double c = 0.0;
  double mu = 0.0;
  std::string fit;      // which fit gave them: "ndt_bulk" or "ndt_bulk_mu_fixed"
  std::uint32_t dimension = 0;
  double v_vib_mm_s = 0.0;  // of the source job
  std::optional<ndt::SampledProfile> settled_profile;
};

// From a job's files: summary.json (model, dimension, fits, repose_slope) and, when
// present, settled_profile.csv. The free fit (c, mu) is used when it converged; otherwise
// the mu-fixed fit with mu = the repose slope, as SPEC §8 does for laboratory data.
// Throws std::invalid_argument with a message naming the source when the job is not a
// DEM job or gave no fit.
Calibration calibration_from_files(const std::map<std::string, std::string>& files, const std::string& source);

// A `pileflow run --out DIR` directory.
Calibration calibration_from_directory(const std::string& dir);

// A job stored by pileflowd (its exported files; the job must have succeeded).
Calibration calibration_from_daemon(std::int64_t id, const ConnectionOptions& options);

// An existing directory, else an all-digit id (asked of the daemon).
Calibration load_calibration(const std::string& source, const ConnectionOptions& options);

// Sets model = ndt, ndt_c and ndt_mu. Throws std::invalid_argument when the source's
// dimension differs from the spec's (c and mu of a planar pile are not those of a cone).
void apply_calibration(const Calibration& calibration, proto::JobSpec& spec);

}  // namespace pileflow::client

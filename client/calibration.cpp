#include "client/calibration.h"

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/analysis/lab_file.h"

namespace pileflow::client {
namespace {

namespace fs = std::filesystem;

double number_at(const nlohmann::json& object, const std::string& key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : std::nan("");
}

analysis::LabProfiles read_profiles(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  return analysis::read_lab_profiles(in, name);
}

// The continuum problem of the source job's scene, from its profiles.csv header (SPEC §5:
// v_vib = A 2 pi f; bins of the file's pitch, frames at its rate).
ndt::Problem problem_of(const analysis::LabHeader& header, std::size_t cells, double c, double mu) {
  ndt::Problem p;
  p.geometry = header.geometry;
  p.law.c = c;
  p.law.mu = mu;
  p.law.v_vib_mm_s = header.amplitude_mm * 2.0 * std::numbers::pi * header.frequency_hz;
  p.disk_radius_mm = header.disk_radius_mm;
  p.cells = cells;
  p.sample_rate_hz = header.frame_rate_hz;
  p.output_bin_mm = header.pixel_pitch_mm;
  return p;
}

// The profile estimator: the model fitted to the job's h(r, t), started from the point fit.
void fit_on_profiles(const std::map<std::string, std::string>& files, const std::string& source,
                     const CalibrationOptions& options, double repose_slope, Calibration& out) {
  const auto text = files.find("profiles.csv");
  if (text == files.end()) {
    throw std::invalid_argument("--calibrated-from " + source +
                                ": no profiles.csv, which --calibrate-on profile fits (--calibrate-on points "
                                "uses the job's point fit instead)");
  }
  const analysis::LabProfiles profiles = read_profiles(text->second, source + "/profiles.csv");
  const bool have_points = !out.points_fit.empty();
  const double start_c = have_points ? out.points_c : 0.1;
  ndt::ProfileFitOptions fit_options;
  // The start must lie inside the fit's bounds on mu.
  const double start_mu = std::min(have_points ? out.points_mu : (repose_slope > 0.0 ? repose_slope : 0.45),
                                   0.9 * fit_options.mu_max);
  fit_options.empty_bins = ndt::ProfileFitOptions::EmptyBins::bare_floor;  // a DEM bin with no grain
  fit_options.edge_exclusion_mm = options.edge_exclusion_mm;
  const ndt::Problem start = problem_of(profiles.header, options.cells, start_c, start_mu);
  try {
    out.profile_fit = ndt::fit_profile(profiles.series, start, fit_options);
    if (have_points) {
      ndt::Problem points = start;
      points.law.mu = out.points_mu;
      out.points_misfit = ndt::profile_misfit(profiles.series, points, fit_options);
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("--calibrated-from " + source + ": " + e.what());
  }
  if (!out.profile_fit->ok) {
    throw std::invalid_argument("--calibrated-from " + source + ": the fit to profiles.csv gave no c and mu: " +
                                out.profile_fit->note + " (--calibrate-on points uses the job's point fit)");
  }
  out.c = out.profile_fit->c;
  out.mu = out.profile_fit->mu;
  out.fit = "profile";
}

}  // namespace

CalibrationEstimator parse_estimator(const std::string& name) {
  if (name == "profile") return CalibrationEstimator::profile;
  if (name == "points") return CalibrationEstimator::points;
  throw std::invalid_argument("invalid --calibrate-on = " + name + ": allowed profile or points");
}

const char* to_string(CalibrationEstimator estimator) {
  switch (estimator) {
    case CalibrationEstimator::profile:
      return "profile";
    case CalibrationEstimator::points:
      return "points";
  }
  return "?";
}

Calibration calibration_from_files(const std::map<std::string, std::string>& files, const std::string& source,
                                   const CalibrationOptions& options) {
  const auto summary_text = files.find("summary.json");
  if (summary_text == files.end()) {
    throw std::invalid_argument("--calibrated-from " + source + ": no summary.json (is it a pileflow run --out directory?)");
  }
  nlohmann::json summary;
  try {
    summary = nlohmann::json::parse(summary_text->second);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument("--calibrated-from " + source + ": summary.json is not JSON: " + e.what());
  }
  if (summary.value("model", "") != "dem") {
    throw std::invalid_argument("--calibrated-from " + source + ": that job ran model " +
                                summary.value("model", std::string("?")) + "; c and mu come from a DEM job");
  }
  Calibration out;
  out.source = source;
  out.estimator = options.estimator;
  out.dimension = summary.value("dimension", 0u);
  out.v_vib_mm_s = number_at(summary, "v_vib_mm_s");
  const nlohmann::json fits = summary.value("fits", nlohmann::json::object());
  const double c = number_at(fits, "c"), mu = number_at(fits, "mu");
  const double c_fixed = number_at(fits, "c_mu_fixed"), repose = number_at(summary, "repose_slope");
  if (c > 0.0 && mu > 0.0) {
    out.points_c = c;
    out.points_mu = mu;
    out.points_fit = "ndt_bulk";
  } else if (c_fixed > 0.0 && repose > 0.0) {
    out.points_c = c_fixed;
    out.points_mu = repose;
    out.points_fit = "ndt_bulk_mu_fixed";
  }
  if (options.estimator == CalibrationEstimator::points) {
    if (out.points_fit.empty()) {
      throw std::invalid_argument("--calibrated-from " + source +
                                  ": that job's NDT fits gave no c and mu (too few admitted points?)");
    }
    out.c = out.points_c;
    out.mu = out.points_mu;
    out.fit = out.points_fit;
  } else {
    fit_on_profiles(files, source, options, repose, out);
  }
  const auto settled = files.find("settled_profile.csv");
  if (settled != files.end()) {
    const analysis::LabProfiles profiles = read_profiles(settled->second, source + "/settled_profile.csv");
    if (profiles.series.h_mm.empty()) {
      throw std::invalid_argument("--calibrated-from " + source + ": settled_profile.csv holds no profile");
    }
    out.settled_profile = ndt::SampledProfile{profiles.series.grid, profiles.series.h_mm.front()};
  }
  return out;
}

Calibration calibration_from_directory(const std::string& dir, const CalibrationOptions& options) {
  std::map<std::string, std::string> files;
  for (const char* name : {"summary.json", "profiles.csv", "settled_profile.csv"}) {
    const fs::path path = fs::path(dir) / name;
    if (!fs::exists(path)) continue;
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in && !in.eof()) throw std::invalid_argument("--calibrated-from " + dir + ": cannot read " + path.string());
    files[name] = text.str();
  }
  return calibration_from_files(files, dir, options);
}

Calibration calibration_from_daemon(std::int64_t id, const ConnectionOptions& connection_options,
                                    const CalibrationOptions& options) {
  Connection connection(connection_options);
  proto::Request request;
  request.mutable_export_()->set_id(id);
  const proto::Reply reply = connection.call(request);
  if (reply.jobs_size() != 1) throw std::runtime_error("pileflowd sent no job with the export of " + std::to_string(id));
  std::map<std::string, std::string> files(reply.files().begin(), reply.files().end());
  // The summary is part of the stored result; the files are the job's outputs.
  if (!files.count("summary.json")) files["summary.json"] = reply.jobs(0).result().summary_json();
  return calibration_from_files(files, "job " + std::to_string(id), options);
}

Calibration load_calibration(const std::string& source, const ConnectionOptions& connection,
                             const CalibrationOptions& options) {
  if (fs::is_directory(source)) return calibration_from_directory(source, options);
  const bool numeric = !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
  if (!numeric) {
    throw std::invalid_argument("--calibrated-from " + source +
                                ": neither a directory (pileflow run --out DIR) nor a job id");
  }
  return calibration_from_daemon(std::stoll(source), connection, options);
}

void apply_calibration(const Calibration& calibration, proto::JobSpec& spec) {
  if (calibration.dimension != spec.dimension()) {
    throw std::invalid_argument("--calibrated-from " + calibration.source + ": that job is " +
                                std::to_string(calibration.dimension) + "D and this one " +
                                std::to_string(spec.dimension()) + "D; set dimension to match");
  }
  spec.set_model(proto::MODEL_NDT);
  spec.set_ndt_c(calibration.c);
  spec.set_ndt_mu(calibration.mu);
}

}  // namespace pileflow::client

#include "client/calibration.h"

#include <cmath>
#include <filesystem>
#include <fstream>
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

}  // namespace

Calibration calibration_from_files(const std::map<std::string, std::string>& files, const std::string& source) {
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
  out.dimension = summary.value("dimension", 0u);
  out.v_vib_mm_s = number_at(summary, "v_vib_mm_s");
  const nlohmann::json fits = summary.value("fits", nlohmann::json::object());
  const double c = number_at(fits, "c"), mu = number_at(fits, "mu");
  const double c_fixed = number_at(fits, "c_mu_fixed"), repose = number_at(summary, "repose_slope");
  if (c > 0.0 && mu > 0.0) {
    out.c = c;
    out.mu = mu;
    out.fit = "ndt_bulk";
  } else if (c_fixed > 0.0 && repose > 0.0) {
    out.c = c_fixed;
    out.mu = repose;
    out.fit = "ndt_bulk_mu_fixed";
  } else {
    throw std::invalid_argument("--calibrated-from " + source +
                                ": that job's NDT fits gave no c and mu (too few admitted points?)");
  }
  const auto settled = files.find("settled_profile.csv");
  if (settled != files.end()) {
    std::istringstream in(settled->second);
    const analysis::LabProfiles profiles = analysis::read_lab_profiles(in, source + "/settled_profile.csv");
    if (profiles.series.h_mm.empty()) {
      throw std::invalid_argument("--calibrated-from " + source + ": settled_profile.csv holds no profile");
    }
    out.settled_profile = ndt::SampledProfile{profiles.series.grid, profiles.series.h_mm.front()};
  }
  return out;
}

Calibration calibration_from_directory(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const char* name : {"summary.json", "settled_profile.csv"}) {
    const fs::path path = fs::path(dir) / name;
    if (!fs::exists(path)) continue;
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in && !in.eof()) throw std::invalid_argument("--calibrated-from " + dir + ": cannot read " + path.string());
    files[name] = text.str();
  }
  return calibration_from_files(files, dir);
}

Calibration calibration_from_daemon(std::int64_t id, const ConnectionOptions& options) {
  Connection connection(options);
  proto::Request request;
  request.mutable_export_()->set_id(id);
  const proto::Reply reply = connection.call(request);
  if (reply.jobs_size() != 1) throw std::runtime_error("pileflowd sent no job with the export of " + std::to_string(id));
  std::map<std::string, std::string> files(reply.files().begin(), reply.files().end());
  // The summary is part of the stored result; the files are the job's outputs.
  if (!files.count("summary.json")) files["summary.json"] = reply.jobs(0).result().summary_json();
  return calibration_from_files(files, "job " + std::to_string(id));
}

Calibration load_calibration(const std::string& source, const ConnectionOptions& options) {
  if (fs::is_directory(source)) return calibration_from_directory(source);
  const bool numeric = !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
  if (!numeric) {
    throw std::invalid_argument("--calibrated-from " + source +
                                ": neither a directory (pileflow run --out DIR) nor a job id");
  }
  return calibration_from_daemon(std::stoll(source), options);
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

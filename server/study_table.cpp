#include "server/study_table.h"

#include <cmath>
#include <cstdlib>

#include "core/analysis/fits.h"
#include "core/analysis/study.h"
#include "core/job/outputs.h"
#include "core/job/spec.h"
#include "server/request_error.h"
#include "server/table.h"
#include "core/util/json_number.h"

namespace pileflow::server {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();


analysis::StudyOptions options_of(const StudyQuery& query) {
  analysis::StudyOptions options;
  if (query.mu == "pooled") {
    options.mu_mode = analysis::MuMode::pooled;
  } else if (query.mu == "repose") {
    options.mu_mode = analysis::MuMode::repose;
  } else {
    char* end = nullptr;
    const double value = std::strtod(query.mu.c_str(), &end);
    if (query.mu.empty() || *end != '\0' || !std::isfinite(value) || !(value > 0.0 && value < 2.0)) {
      throw RequestError(proto::BAD_REQUEST, "table --mu " + query.mu +
                                                 ": allowed pooled, repose or a number in (0, 2) (a slope |grad h|)");
    }
    options.mu_mode = analysis::MuMode::fixed;
    options.mu_value = value;
  }
  if (!std::isfinite(query.reference_slope) || !(query.reference_slope > 0.0 && query.reference_slope < 2.0)) {
    throw RequestError(proto::BAD_REQUEST, "table --reference-slope " + job::format_number(query.reference_slope) +
                                               ": allowed a number in (0, 2) (a slope |grad h|)");
  }
  options.reference_slope = query.reference_slope;
  // Each job's points are admitted by its own thickness limit below (as in its per-job
  // fits), so the study applies none of its own.
  options.min_h_mm = 0.0;
  return options;
}

// One job's points, admitted as its per-job fits admit them (analysis::refusal_of with
// the job's own min_h; the s >= mu test is the study's, with the mu it uses).
analysis::JobPoints job_points(const FitRow& row, const std::vector<analysis::MeasurementRow>& measured) {
  const analysis::SimulationOptions settings = job::analysis_options(row.spec, row.repose_slope);
  const double min_h_mm = settings.min_h_grains * settings.grain_d_mm;
  const analysis::FitPoints points = analysis::fit_points(measured);
  analysis::JobPoints job;
  job.job_id = row.job_id;
  job.v_vib_mm_s = settings.v_vib_mm_s;
  job.repose_slope = row.repose_slope;
  for (const auto& p : points.bulk) {
    if (!analysis::refusal_of(p, min_h_mm, nan)) job.bulk.push_back(p);
  }
  for (const auto& p : points.surface) {
    if (!analysis::refusal_of(p, min_h_mm, nan)) job.surface.push_back(p);
  }
  job.layer = points.layer;
  return job;
}

void put(nlohmann::json& row, const std::string& name, const analysis::Estimate& e) {
  row[name] = util::number_or_null(e.value);
  row[name + "_err"] = util::number_or_null(e.err);
  row[name + "_err_bootstrap"] = util::number_or_null(e.err_bootstrap);
}

std::string joined_key(const nlohmann::json& key, const std::vector<std::string>& by) {
  std::string text;
  for (const auto& field : by) text += (text.empty() ? "" : " ") + field + "=" + key[field].get<std::string>();
  return text.empty() ? "all" : text;
}

}  // namespace

nlohmann::json study_table_json(const std::vector<std::shared_ptr<const FitRow>>& rows,
                                const std::vector<std::string>& by,
                                const std::map<std::int64_t, std::vector<analysis::MeasurementRow>>& measurements,
                                const StudyQuery& query) {
  const analysis::StudyOptions options = options_of(query);
  for (const auto& name : by) spec_field_text(proto::JobSpec(), name);  // unknown fields first
  if (rows.empty()) {
    throw RequestError(proto::NOT_FOUND, "table --mu " + query.mu + ": no succeeded jobs" +
                                             (query.preset.empty() ? "" : " of preset " + query.preset) +
                                             " in the selection: nothing to fit");
  }
  if (options.mu_mode == analysis::MuMode::pooled) {
    std::map<std::uint32_t, std::size_t> dimensions;
    for (const auto& row : rows) ++dimensions[row->spec.dimension()];
    if (dimensions.size() > 1) {
      throw RequestError(proto::BAD_REQUEST,
                         "table --mu pooled: the selection holds " + std::to_string(dimensions[2]) + " 2D and " +
                             std::to_string(dimensions[3]) +
                             " 3D jobs; one mu is shared by jobs of one dimension only: add --dimension 2 or "
                             "--dimension 3 (or --preset)");
    }
  }
  std::map<std::int64_t, const FitRow*> by_id;
  for (const auto& row : rows) by_id[row->job_id] = row.get();

  // The groups of the per-job table: the same keys in the same order, and its mean ± sd
  // of the per-job fits beside the pooled values.
  const nlohmann::json per_job = fit_table(rows, by);
  std::vector<analysis::StudyGroup> groups;
  std::vector<std::string> missing;  // per group: jobs that stored no measurements
  for (const auto& group_row : per_job["rows"]) {
    analysis::StudyGroup group;
    group.key = joined_key(group_row["key"], by);
    std::string without;
    for (const auto& id : group_row["jobs"]) {
      const std::int64_t job_id = id.get<std::int64_t>();
      const auto m = measurements.find(job_id);
      if (m == measurements.end() || m->second.empty()) {
        without += (without.empty() ? "" : ", ") + std::to_string(job_id);
        continue;
      }
      group.jobs.push_back(job_points(*by_id.at(job_id), m->second));
    }
    groups.push_back(std::move(group));
    missing.push_back(without);
  }
  // The shared mu needs 2 admitted v_bar points in every group it fits: a group short of
  // them is left out of it (and says so) rather than failing the whole table.
  std::vector<std::string> left_out(groups.size());
  std::vector<analysis::StudyGroup> fitted = groups;
  if (options.mu_mode == analysis::MuMode::pooled) {
    for (std::size_t g = 0; g < groups.size(); ++g) {
      std::size_t admitted = 0;
      for (const auto& job : groups[g].jobs) admitted += job.bulk.size();  // admitted per job above
      if (!groups[g].jobs.empty() && admitted < 2) {
        left_out[g] = "fewer than 2 admissible v_bar points (" + std::to_string(admitted) +
                      " after refusing thin, non-finite and s <= 0 ones): left out of the shared mu fit";
        fitted[g].jobs.clear();
      }
    }
  }
  const analysis::StudyTable table = analysis::study_table(fitted, options);

  nlohmann::json out = {{"by", by},
                        {"mu_mode", analysis::to_string(options.mu_mode)},
                        {"mu", util::number_or_null(table.mu.value)},
                        {"mu_err", util::number_or_null(table.mu.err)},
                        {"mu_err_bootstrap", util::number_or_null(table.mu.err_bootstrap)},
                        {"reference_slope", options.reference_slope},
                        {"bootstrap_samples", options.bootstrap_samples},
                        {"note", table.note},
                        {"rows", nlohmann::json::array()}};
  // study_table leaves out groups without jobs (every job lacked measurements); the rest
  // keep their order.
  std::size_t next = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const nlohmann::json& group_row = per_job["rows"][g];
    nlohmann::json row = {{"key", group_row["key"]}, {"jobs", group_row["jobs"]}};
    std::string note;
    if (!missing[g].empty()) note = "no measurements stored for job(s) " + missing[g];
    if (!left_out[g].empty()) note += (note.empty() ? "" : "; ") + left_out[g];
    if (fitted[g].jobs.empty()) {
      row["n_jobs"] = groups[g].jobs.size();
      row["n_points"] = 0;
      for (const char* name : {"c", "c0", "a", "v_bar_ref", "mu_free"}) put(row, name, analysis::Estimate{});
      row["mu"] = nullptr;
      row["v_vib_mm_s"] = nullptr;
      row["c_mu_correlation"] = nullptr;
    } else {
      const analysis::StudyRow& r = table.rows.at(next++);
      row["n_jobs"] = r.n_jobs;
      row["n_points"] = r.n_points;
      row["mu"] = util::number_or_null(r.mu);
      row["v_vib_mm_s"] = util::number_or_null(r.v_vib_mm_s);
      put(row, "c", r.c);
      put(row, "c0", r.c0);
      put(row, "a", r.a);
      put(row, "v_bar_ref", r.v_bar_ref);
      put(row, "mu_free", r.mu_free);
      row["c_mu_correlation"] = util::number_or_null(r.c_mu_correlation);
      if (!r.note.empty()) note += (note.empty() ? "" : "; ") + r.note;
    }
    row["reference_slope"] = options.reference_slope;
    row["note"] = note;
    nlohmann::json fits = nlohmann::json::object();
    for (const auto& [name, value] : group_row["values"].items()) {
      fits[name] = {{"mean", value["mean"]}, {"sd", value["sd"]}, {"n", value["n"]}};
      if (value.contains("fit_error")) fits[name]["fit_error"] = value["fit_error"];
    }
    row["per_job"] = fits;
    out["rows"].push_back(std::move(row));
  }
  return out;
}

}  // namespace pileflow::server

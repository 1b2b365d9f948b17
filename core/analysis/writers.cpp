#include "core/analysis/writers.h"

#include <cmath>

#include "core/analysis/number_text.h"
#include "core/analysis/result_schema.h"
#include "core/util/json_number.h"

namespace pileflow::analysis {
namespace {


std::string join(std::initializer_list<double> values) {
  std::string line;
  bool first = true;
  for (double v : values) {
    if (!first) line += ",";
    line += number_text(v);
    first = false;
  }
  return line + "\n";
}

}  // namespace

std::string profiles_csv(const ProfileSeries& series, LabHeader header) {
  header.geometry = series.grid.geometry;
  header.pixel_pitch_mm = series.grid.pitch_mm;
  header.first_pixel_r_mm = series.grid.r0_mm;
  header.wall_radius_mm = series.grid.wall_radius_mm;
  return write_lab_profiles(LabProfiles{header, series});
}

std::string measurements_csv(const std::vector<MeasurementRow>& rows) { return schema::to_csv(rows); }

std::string velocity_profiles_csv(const std::vector<VelocityProfile>& profiles) {
  std::string out = "t_a_s,t_b_s,r_mm,h_mm,depth_mm,v_mm_s,v_err_mm_s,grains\n";
  for (const auto& p : profiles) {
    for (const auto& bin : p.bins) {
      out += join({p.t_a_s, p.t_b_s, p.r_mm, p.h_mm, bin.depth_mm, bin.velocity_mm_s, bin.std_error_mm_s,
                   static_cast<double>(bin.grains)});
    }
  }
  return out;
}

nlohmann::json fit_json(const FitResult& fit, const std::vector<MeasurementRow>& rows) {
  nlohmann::json j;
  j["name"] = fit.name;
  j["ok"] = fit.ok;
  j["note"] = fit.note;
  for (const auto& p : fit.parameters) j["parameters"][p.name] = {{"value", util::number_or_null(p.value)}, {"std_error", util::number_or_null(p.std_error)}};
  for (const auto& p : fit.fixed) j["fixed"][p.name] = util::number_or_null(p.value);
  j["points_used"] = fit.used.size();
  j["points_refused"] = fit.refused.size();
  nlohmann::json refused = nlohmann::json::array();
  for (const auto& r : fit.refused) {
    nlohmann::json entry{{"index", r.index}, {"reason", to_string(r.reason)}};
    if (!r.detail.empty()) entry["detail"] = r.detail;
    if (r.index < rows.size()) entry["t_s"] = util::number_or_null(rows[r.index].t_s), entry["r_mm"] = util::number_or_null(rows[r.index].r_mm);
    refused.push_back(entry);
  }
  j["refused"] = refused;
  j["used"] = fit.used;
  j["loss"] = fit.loss;
  if (!fit.robust_weight.empty()) j["robust_weight"] = fit.robust_weight;
  j["chi2_per_dof"] = util::number_or_null(fit.chi2_per_dof);
  j["r_squared"] = util::number_or_null(fit.r_squared);
  j["correlation"] = util::number_or_null(fit.correlation);
  j["admitted_slope_range"] = {util::number_or_null(fit.slope_min), util::number_or_null(fit.slope_max)};
  j["reference_slope"] = util::number_or_null(fit.reference_slope);
  j["model_at_reference"] = {{"value", util::number_or_null(fit.model_at_reference)}, {"std_error", util::number_or_null(fit.model_at_reference_err)}};
  return j;
}

nlohmann::json fits_json(const AnalysisResult& result) {
  nlohmann::json j;
  const auto& rows = result.measurements;
  for (const FitResult* fit : result.fits.all()) {
    j["fits"][fit->name] = fit_json(*fit, rows);
  }
  nlohmann::json consistency = nlohmann::json::array();
  for (const auto& r : rows) {
    consistency.push_back({{"t_s", util::number_or_null(r.t_s)},
                           {"r_mm", util::number_or_null(r.r_mm)},
                           {"slope", util::number_or_null(r.slope)},
                           {"v_bar_mm_s", util::number_or_null(r.v_bar_mm_s)},
                           {"v_bar_pred_mm_s", util::number_or_null(r.v_bar_pred_mm_s)},
                           {"v_t0_mm_s", util::number_or_null(r.v_t0_mm_s)},
                           {"v_t0_err_mm_s", util::number_or_null(r.v_t0_err_mm_s)},
                           {"h_s_mm", util::number_or_null(r.h_s_mm)},
                           {"h_s_err_mm", util::number_or_null(r.h_s_err_mm)},
                           {"flux_window_s", util::number_or_null(r.dt_s)},
                           {"slope_window_clipped", r.slope_window_clipped},
                           {"slope_window_lowest_h_mm", util::number_or_null(r.slope_window_lowest_h_mm)}});
  }
  j["consistency"] = consistency;
  return j;
}

nlohmann::json replicates_json(const ReplicateSummary& summary) {
  nlohmann::json j;
  j["replicates"] = summary.replicates;
  for (const auto& [fit_name, by_parameter] : summary.spread) {
    for (const auto& [parameter, s] : by_parameter) {
      j["spread"][fit_name][parameter] = {{"mean", util::number_or_null(s.mean)}, {"sd", util::number_or_null(s.sd)}, {"se", util::number_or_null(s.se)}, {"n", s.n}};
    }
  }
  for (const FitResult* fit : summary.pooled.all()) {
    j["pooled"][fit->name] = fit_json(*fit, {});
  }
  return j;
}

proto::Fit to_proto(const FitResult& fit, const std::vector<MeasurementRow>& rows) {
  proto::Fit out;
  out.set_name(fit.name);
  for (const auto& p : fit.parameters) {
    auto* parameter = out.add_parameters();
    parameter->set_name(p.name);
    parameter->set_value(p.value);
    parameter->set_std_error(p.std_error);
  }
  out.set_points_used(static_cast<std::uint32_t>(fit.used.size()));
  out.set_points_refused(static_cast<std::uint32_t>(fit.refused.size()));
  out.set_chi2_per_dof(fit.chi2_per_dof);
  out.set_r_squared(fit.r_squared);
  out.set_json(fit_json(fit, rows).dump());
  return out;
}

void fill_fits(const AnalysisResult& analysis, proto::Result& result) {
  for (const FitResult* fit : analysis.fits.all()) {
    *result.add_fits() = to_proto(*fit, analysis.measurements);
  }
}

}  // namespace pileflow::analysis

#include "core/job/outputs.h"

#include <cmath>
#include <numbers>

#include "core/analysis/result_schema.h"
#include "core/analysis/writers.h"
#include "core/job/dem_job.h"
#include "core/job/spec.h"
#include "core/util/json_number.h"

namespace pileflow::job {
namespace {

using nlohmann::json;


analysis::LabHeader header_of(const proto::JobSpec& spec, double repose_slope) {
  analysis::LabHeader h;
  h.geometry = spec.dimension() == 2 ? analysis::Geometry::planar : analysis::Geometry::axisymmetric;
  h.pixel_pitch_mm = spec.grain_diameter_mm();
  h.first_pixel_r_mm = 0.5 * spec.grain_diameter_mm();
  h.frame_rate_hz = spec.sample_rate_hz();
  h.amplitude_mm = spec.amplitude_mm();
  h.frequency_hz = spec.frequency_hz();
  h.grain_diameter_mm = spec.grain_diameter_mm();
  h.repose_slope = repose_slope;
  h.disk_radius_mm = spec.disk_radius_mm();
  h.analysis_r_mm = analysis_radii_mm(spec);  // the job's own analysis, for analyze --job-parameters
  h.flux_window_s = spec.flux_window_s();
  h.slope_half_window_mm = spec.slope_half_window_mm();
  return h;
}

}  // namespace

analysis::SimulationOptions analysis_options(const proto::JobSpec& spec, double repose_slope) {
  analysis::SimulationOptions o;
  o.geometry = spec.dimension() == 2 ? analysis::Geometry::planar : analysis::Geometry::axisymmetric;
  o.radii_mm = analysis_radii_mm(spec);
  o.slope_half_window_mm = spec.slope_half_window_mm();
  o.flux_window_s = spec.flux_window_s();
  o.v_vib_mm_s = v_vib_mm_s(spec);
  o.repose_slope = repose_slope;
  o.grain_d_mm = spec.grain_diameter_mm();
  return o;
}

void fill_outputs(const proto::JobSpec& spec, const analysis::ProfileSeries& series,
                  const std::vector<double>& settled_profile_mm, const analysis::AnalysisResult& analysis,
                  const RunSummary& summary, Output& out) {
  proto::Result& r = out.result;
  const analysis::LabHeader header = header_of(spec, r.repose_slope());
  out.files["profiles.csv"] = analysis::profiles_csv(series, header);
  if (!settled_profile_mm.empty()) {
    analysis::ProfileSeries settled;
    settled.grid = series.grid;
    settled.t_s = {0.0};
    settled.h_mm = {settled_profile_mm};
    out.files["settled_profile.csv"] = analysis::profiles_csv(settled, header);
  }
  out.files["measurements.csv"] = analysis::measurements_csv(analysis.measurements);
  out.files["velocity_profiles.csv"] = analysis::velocity_profiles_csv(analysis.velocity_profiles);
  out.files["fits.json"] = analysis::fits_json(analysis).dump(2) + "\n";
  analysis::fill_fits(analysis, r);
  *r.mutable_measurements() = analysis::schema::to_table(analysis.measurements);
  analysis::schema::fill_scalars({spec, r, analysis}, r);

  // Fitted values by parameter name, null where a fit gave none.
  json fit_values = json::object();
  for (const analysis::FitResult* fit : analysis.fits.all()) {
    const std::string suffix = fit == &analysis.fits.ndt_bulk_mu_fixed ? "_mu_fixed" : "";
    for (const auto& p : fit->parameters) {
      fit_values[p.name + suffix] = util::number_or_null(fit->ok ? p.value : NAN);
      fit_values[p.name + suffix + "_err"] = util::number_or_null(fit->ok ? p.std_error : NAN);
    }
    fit_values[fit->name + "_points_used"] = fit->used.size();
  }

  json s;
  s["model"] = spec.model() == proto::MODEL_DEM ? "dem" : "ndt";
  s["dimension"] = spec.dimension();
  // A sector job simulated a periodic wedge of this angle; its counts are the wedge's, its
  // volumes, profiles and fits the whole pile's (docs/physics.md §12).
  if (spec.sector_deg() != 0.0) s["sector_deg"] = spec.sector_deg();
  s["spec_hash"] = spec_hash(spec);
  s["grains_initial"] = r.grains_initial();
  s["grains_removed"] = r.grains_removed();
  s["removed_volume"] = summary.removed_volume;
  if (!summary.mass_balance.is_null()) s["mass_balance"] = summary.mass_balance;
  s["repose_slope"] = util::number_or_null(r.repose_slope());
  s["settled"] = summary.settled;
  s["settle_time_s"] = summary.settle_time_s;
  s["steps"] = r.steps();
  s["simulated_s"] = r.simulated_s();
  s["wall_s"] = r.wall_s();
  s["grain_steps_per_s"] = r.grain_steps_per_s();
  s["state_hash"] = r.state_hash();
  s["v_vib_mm_s"] = v_vib_mm_s(spec);
  s["fits"] = fit_values;
  s["scalars"] = analysis::schema::scalars_json(r);
  json files = json::array();
  for (const auto& [name, content] : out.files) files.push_back(name);
  s["files"] = files;
  out.summary = s;
  r.set_summary_json(s.dump());
}

}  // namespace pileflow::job

#pragma once
// The result files as strings (the core does no file I/O) and the proto::Fit messages.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/analysis/lab_file.h"
#include "core/analysis/pattern_match.h"
#include "core/analysis/replicates.h"
#include "core/analysis/simulation.h"
#include "pileflow.pb.h"

namespace pileflow::analysis {

// profiles.csv in the `# pileflow-profiles v1` format, so a simulated series can be
// re-analysed like a laboratory one. Geometry, pitch and first pixel come from the
// series' grid; the rest of `header` (frame rate, amplitude, ...) is written as given.
std::string profiles_csv(const ProfileSeries& series, LabHeader header);

// measurements.csv: the columns of schema::measurement_columns() (result_schema.h) in
// order; NaN where a value is unavailable.
std::string measurements_csv(const std::vector<MeasurementRow>& rows);

// velocity_profiles.csv: t_a_s,t_b_s,r_mm,h_mm,depth_mm,v_mm_s,v_err_mm_s,grains.
std::string velocity_profiles_csv(const std::vector<VelocityProfile>& profiles);

// One fit in full: parameters, fixed values, points used and refused (with t and r of the
// refused rows), goodness of fit, correlation, admitted slope range, reference value.
nlohmann::json fit_json(const FitResult& fit, const std::vector<MeasurementRow>& rows);

// fits.json: {"fits": {name: fit_json}, "consistency": [{t_s, r_mm, slope, v_bar_mm_s,
// v_bar_pred_mm_s, v_t0_mm_s, h_s_mm}], ...}. NaN is written as null.
nlohmann::json fits_json(const AnalysisResult& result);
nlohmann::json replicates_json(const ReplicateSummary& summary);

// Appends ndt_bulk (c, mu), ndt_bulk_mu_fixed (c), ndt_surface (c0) and layer (a) to
// result.fits; each Fit's json field holds fit_json.
void fill_fits(const AnalysisResult& analysis, proto::Result& result);
proto::Fit to_proto(const FitResult& fit, const std::vector<MeasurementRow>& rows);

}  // namespace pileflow::analysis

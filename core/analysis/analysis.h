#pragma once
// pileflow::analysis — SPEC §7–§9 on simulated grain frames and on laboratory profiles.
// Read-only functions of snapshots and profile series, in laboratory units (mm, s).
//
// Calling sequence for a simulation job (core/job):
//
//   // while vibrating, every 1 / sample_rate_hz from t = 0 (end of the ramp):
//   SurfaceProfile p = surface_profile(frame, geometry, d, bins, d);   // bins = R / d
//   series.grid = p.grid; series.t_s.push_back(t); series.h_mm.push_back(p.h_mm);
//
//   // at each t_n of measurement_times(0, duration, flux_window) and each analysis r:
//   //   keep the grain frame a at t_n and b after velocity_periods / f, then
//   VelocityProfile v = velocity_profile(a, b, mean_profile(h_at_a, h_at_b), series.grid,
//                                        r, column_width_mm, d);
//
//   // at the end:
//   AnalysisResult result = analyze_simulation(series, velocity_profiles, options);
//   files["profiles.csv"]          = profiles_csv(series, lab_header);
//   files["measurements.csv"]      = measurements_csv(result.measurements);
//   files["velocity_profiles.csv"] = velocity_profiles_csv(result.velocity_profiles);
//   files["fits.json"]             = fits_json(result).dump(2);
//   fill_fits(result, proto_result);   // ndt_bulk, ndt_bulk_mu_fixed, ndt_surface, layer
//
// Replicates: combine_replicates(results, fit_options) gives mean / sd / se per parameter
// and a pooled fit. Laboratory files: read_lab_profiles, then analyze_laboratory.
#include "core/analysis/fits.h"
#include "core/analysis/flux.h"
#include "core/analysis/frame.h"
#include "core/analysis/lab_file.h"
#include "core/analysis/laboratory.h"
#include "core/analysis/measurements.h"
#include "core/analysis/pattern_match.h"
#include "core/analysis/profile_ops.h"
#include "core/analysis/replicates.h"
#include "core/analysis/simulation.h"
#include "core/analysis/slope.h"
#include "core/analysis/surface_profile.h"
#include "core/analysis/velocity_profile.h"
#include "core/analysis/writers.h"

#pragma once
// The analysis of a laboratory profile series (SPEC §9): SPEC §7.2–§7.4, §7.7 and §8.
#include <string>
#include <vector>

#include "core/analysis/lab_file.h"
#include "core/analysis/pattern_match.h"
#include "core/analysis/simulation.h"

namespace pileflow::analysis {

struct LabOptions {
  std::vector<double> radii_mm{5.0, 15.0, 25.0, 35.0};  // the study's analysis radii
  double slope_half_window_mm = 5.0;
  double flux_window_s = 0.1;
  PatternOptions pattern;     // dt0_s is replaced per radius by study_dt0_s(r) unless...
  bool study_dt0 = true;      // ...this is false, then pattern.dt0_s serves every radius
  double min_h_grains = 2.0;  // thinner points are refused by the fits
  // Pattern matching leaves out the part of a window where the pile is thinner than this
  // (the bare or nearly bare disk near the edge, whose texture does not move with the flow).
  double min_layer_grains = 2.0;
  double reference_slope = not_available;
  // Warnings (docs/analysis.md): fewer surface velocities than this entered the c0 fit...
  std::size_t min_surface_points = 10;
  // ...or c0's standard error is above this fraction of c0.
  double max_c0_relative_error = 0.2;
};

struct LabAnalysis {
  AnalysisResult result;  // rows (v_t0 from pattern matching, h_s NaN) and fits
  std::vector<PatternMatch> pattern_matches;  // one per row, same order
  double v_vib_mm_s = 0.0;
  double mu = 0.0;  // the repose slope from the header: fixes mu in ndt_bulk_mu_fixed and ndt_surface
  std::vector<std::string> warnings;  // results that should not be trusted as they stand
};

// Rows at t_n = 0.1 sqrt(2)^n s on the file's clock and at options.radii_mm; the fits are
// ndt_bulk_mu_fixed (c, the result) and ndt_surface (c0), both with mu = repose slope;
// ndt_bulk (c, mu free) is reported beside them, and layer stays empty (no h_s from
// profiles). Each row's pattern match is judged against the row's flux
// (judge_against_flux); a refused match leaves v_t0 NaN with the reason in v_t0_refusal,
// and ndt_surface refuses that row with it.
// The pattern options analyze_laboratory uses at r: options.pattern with the study's
// Dt_0 (unless study_dt0 is false), the disk radius and the thin-layer limit of the file.
PatternOptions pattern_options_at(const LabProfiles& profiles, const LabOptions& options, double r_mm);
LabAnalysis analyze_laboratory(const LabProfiles& profiles, const LabOptions& options);

}  // namespace pileflow::analysis

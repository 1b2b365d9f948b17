#pragma once
// Calibration of the continuum model (SPEC §10) on a whole profile series h(r, t): the
// (c, mu) that make the model, started from the series' first frame, reproduce all its
// frames best in least squares. The other estimator, the SPEC §8 fit of v_bar against slope
// at a few points, uses a small part of the same data; this one measures the model by
// what it is used for, the profiles (docs/ndt.md, "Calibration on the whole profile").
//
// Residuals: for every observed frame k (from the first, t_0) and bin i,
//     e_ki = sqrt(w_i) (h_model(r_i, t_k) - h_obs(r_i, t_k)),  w_i = 1 (planar) or r_i (axisymmetric),
// the model run from h_obs(r, t_0) (SampledProfile rules: linear between samples, falling to
// zero at the disk edge beyond the last one) on its own mesh and averaged onto the observed
// bins (profile_transfer.h). Minimised by Levenberg–Marquardt (analysis::fit_curve) over
// log c and u, mu = mu_min + (mu_max - mu_min) / (1 + exp(-u)), so c > 0 and mu stays
// inside its bounds throughout. Standard errors from the Jacobian at the optimum, (J^T J)^-1 sigma^2 with sigma^2 = sum e^2 / (n - 2): nominal only
// when the residuals are independent, which model error (a law that misses a systematic
// part of the relaxation) is not.
#include <cstddef>
#include <string>
#include <vector>

#include "core/analysis/frame.h"
#include "core/ndt/problem.h"

namespace pileflow::ndt {

struct ProfileFitOptions {
  // What a NaN observation means. missing: a dropout, left out of the fit (laboratory
  // profiles). bare_floor: an empty bin, no grain over it, h = 0 (DEM profiles: grains
  // that drained over the edge leave bins empty, and the model must predict no pile there too).
  enum class EmptyBins { missing, bare_floor };
  EmptyBins empty_bins = EmptyBins::missing;
  // Bins whose centre lies within this distance of the disk edge are left out (0: none). The
  // model's edge is a cliff with a boundary layer a few cells wide (docs/ndt.md); a DEM pile
  // meets the edge still standing, so the bins nearest it are where the two differ most.
  double edge_exclusion_mm = 0.0;
  // mu is kept inside (mu_min, mu_max). The law itself needs no lower bound: slopes above
  // (1 - cap_margin) mu see its tangent continuation (transport_law.h). The upper bound
  // stops a run towards mu -> infinity at fixed c v_vib / mu^2, the linear law v_bar = K s,
  // which the NDT law approaches there: at mu = 2 its divergence factor 1/(1 - (s/mu)^2)
  // stays below 1.1 up to s = 0.6, steeper than a pile's flank. A fit that ends at either
  // bound is refused with a note saying which.
  double mu_min = 0.0;
  double mu_max = 2.0;
  // The fit is refused (ok = false) when the relative standard error of c or mu exceeds
  // this: the profiles do not pin the parameter down.
  double max_relative_error = 1.0;
};

// Misfit of the best model over a subset of the residuals (one bin over all frames, or one
// frame over all bins).
struct Misfit {
  double position = 0.0;  // r_i in mm (by radius) or t_k in s (by time)
  std::size_t points = 0;
  double rms_mm = 0.0;    // sqrt(mean of (h_model - h_obs)^2), unweighted
  // sqrt(sum w (h_model - h_obs)^2 / sum w h_obs^2); NaN where the observed pile is empty.
  double relative_l2 = 0.0;
};

struct ProfileFit {
  bool ok = false;
  std::string note;  // why not, when !ok; empty otherwise

  double c = 0.0, mu = 0.0;
  double c_err = 0.0, mu_err = 0.0;
  double correlation = 0.0;  // of c and mu
  // sqrt(sum w (h_model - h_obs)^2 / sum w h_obs^2) over every residual: the number to set
  // beside the point calibration's misfit.
  double relative_l2 = 0.0;
  double rms_mm = 0.0;
  // sqrt(sum w (h_obs(t_k) - h_obs(t_0))^2 / sum w h_obs^2): how much the pile changed, the
  // misfit of a model with no flow at all.
  double relative_change = 0.0;
  std::size_t points = 0;  // residuals that entered
  std::size_t frames = 0;  // observed frames used (with at least one residual)
  std::size_t solves = 0;  // model runs the fit took
  std::vector<Misfit> by_radius;  // one per bin with residuals, inner to outer
  std::vector<Misfit> by_time;    // one per frame with residuals
};

// Fits c and mu of `model` to `observed`. From `model` are taken: geometry, v_vib, cap
// margin, disk radius, cells, time step, Newton settings, sample_rate_hz (the observed
// frames must lie on its sampling from t_0) and, as the starting point, law.c and law.mu;
// its initial profile and duration are replaced by the observed first frame and span.
// The observed grid must be the model's output grid (bins of output_bin_mm from the centre,
// as the DEM writes them) or a prefix of it.
// Throws std::invalid_argument for data that cannot be fitted (fewer than 2 frames, an
// empty first frame, another grid, frames off the sampling, fewer than 3 residuals); a
// fit that does not converge, ends with mu at its bound, or leaves c or mu undetermined
// (a pile that does not flow) returns ok = false with a note saying which.
ProfileFit fit_profile(const analysis::ProfileSeries& observed, const Problem& model,
                       const ProfileFitOptions& options = {});

// The same misfits for the model's own c and mu, without fitting (c_err, mu_err and the
// correlation NaN): how well another calibration reproduces the same profiles. ok = false
// with a note when the model fails to solve; the data are checked as by fit_profile.
ProfileFit profile_misfit(const analysis::ProfileSeries& observed, const Problem& model,
                          const ProfileFitOptions& options = {});

}  // namespace pileflow::ndt

#pragma once
// `pileflow plan`: for one job, the estimated wall time and expected error of every
// fidelity the project offers (DEM at several time steps and stiffnesses, the continuum
// model on several grids), and the cheapest one that meets a tolerance. docs/plan.md
// states the model; its numbers come from bench/bench_speed_vs_error (bench/RESULTS.md).
//
// Cost model (one core, unloaded):
//   DEM: grains(spec) * steps(spec) / grain_steps_per_s(dimension)
//        grains from the filled triangle/cone (SPEC §6) at the fill fraction and the mean
//        grain area/volume of SPEC §2; steps = (settle + ramp + duration) / dt with
//        dt = t_col / dt_fraction (SPEC §3) and the settle time taken from the benchmark.
//   NDT: cells * steps / cell_steps_per_s, steps = frame intervals * backward-Euler steps
//        per interval (the solver's fixed 5 ms step, shortened to divide a frame).
// Error model: the benchmark's relative errors of one run against the finest reference,
// read by fidelity and dimension and taken to carry over to the planned job unchanged
// (an assumption: they were measured on one small scene).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pileflow.pb.h"

namespace pileflow::job {

// What the question is about, and so which error counts.
enum class PlanQuantity {
  profile,  // h(r, t) over the run: relative L2
  c,        // the fitted c (relative)
  mu,       // the fitted mu (relative)
};
PlanQuantity plan_quantity_from_name(const std::string& name);  // profile, c, mu
const char* to_string(PlanQuantity quantity);

// One fidelity as measured by the benchmark. Errors are relative, NaN where not measured.
struct MeasuredFidelity {
  proto::Model model = proto::MODEL_DEM;
  std::uint32_t dimension = 2;
  double dt_fraction = 0.0;   // DEM: dt = t_col / dt_fraction
  double stiffness_kn = 0.0;  // DEM: k_n in m g / d
  std::uint32_t cells = 0;    // NDT grid
  double profile_error = 0.0;
  double c_error = 0.0;
  double mu_error = 0.0;
  // A periodic sector of the 3D pile (sector_deg > 0), measured against the whole pile on
  // one disk (measured_radius_mm): the sector's seed mean against the whole pile's (bias),
  // one whole-pile run against the others' mean (spread), and the cost of a sector
  // grain-step relative to a whole-pile one. The *_error fields above are one sector run
  // against the whole pile's mean.
  double sector_deg = 0.0;
  double measured_radius_mm = 0.0;
  double profile_bias = 0.0, c_bias = 0.0, mu_bias = 0.0;
  double profile_spread = 0.0, c_spread = 0.0, mu_spread = 0.0;
  double relative_grain_step_cost = 1.0;
};

struct CostRates {
  double dem_grain_steps_per_s_2d = 0.0;
  double dem_grain_steps_per_s_3d = 0.0;
  double ndt_cell_steps_per_s = 0.0;
  double dem_settle_s = 0.0;  // simulated settling time assumed for a DEM job
};

struct PlanModel {
  CostRates rates;
  std::vector<MeasuredFidelity> fidelities;
};

// The model measured on this machine by bench_speed_vs_error (bench/RESULTS.md).
PlanModel default_plan_model();

// The same model from the benchmark's CSV (bench/speed_vs_error.csv): fidelity rows
// give the errors, and the rates are the totals over the rows (grain-steps over CPU
// seconds per dimension, cell-steps over CPU seconds, mean settling time). A file may
// hold several tables, each starting with its header line ("label,..."). Rows with a
// disk_radius_mm are a sector comparison (bench_speed_vs_error --sectors): its whole-pile
// row (sector_deg 0) is the reference of the sector rows after it on the same disk, and
// neither counts in the rates. Throws std::invalid_argument naming the line of a
// malformed file.
PlanModel plan_model_from_csv(const std::string& csv);

// SPEC §6: free grains that fill the triangle (2D, area R^2 slope over both flanks) or
// cone (3D, volume pi R^3 slope / 3) at fill_fraction, with diameters uniform in
// [min_diameter_ratio d, d] (SPEC §2).
double estimated_grains(const proto::JobSpec& spec);

// SPEC §3: t_col / dt_fraction in seconds for the spec's k_n and restitution.
double dem_time_step_s(const proto::JobSpec& spec);

// (settle_s + ramp + duration) / dt.
double dem_steps(const proto::JobSpec& spec, double settle_s);

// Backward-Euler steps of the continuum run (core/ndt/solve.cpp's frame subdivision).
double ndt_steps(const proto::JobSpec& spec);

struct FidelityEstimate {
  MeasuredFidelity fidelity;
  std::string label;      // "dem dt=t_col/20 kn=1e4", "ndt 80 cells"
  proto::JobSpec spec;    // the job at this fidelity
  double work = 0.0;      // grain-steps (DEM) or cell-steps (NDT)
  double wall_s = 0.0;
  double error = 0.0;     // for the plan's quantity; NaN when not measured
  bool applicable = true; // false: this model cannot answer the question
  std::string note;
};

struct Plan {
  PlanQuantity quantity = PlanQuantity::profile;
  double tolerance = 0.0;
  std::vector<FidelityEstimate> estimates;  // in the model's fidelity order
  std::optional<std::size_t> choice;        // cheapest applicable one with error <= tolerance
};

// The fidelities of the spec's dimension. The continuum model takes c and mu as inputs,
// so it is not applicable to the questions c and mu. A sector is offered for a 3D DEM
// job only where it was measured on a disk no larger than the job's and its bias for the
// question is within the whole pile's seed spread there (the comparison on the largest
// such disk counts); otherwise it is listed with the reason and not chosen.
Plan make_plan(const proto::JobSpec& spec, PlanQuantity quantity, double tolerance, const PlanModel& model);

}  // namespace pileflow::job

#include "core/job/plan.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "core/dem/contact_law.h"
#include "core/job/spec.h"
#include "core/units/units.h"
#include "core/util/csv.h"

namespace pileflow::job {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string label_of(const MeasuredFidelity& f) {
  if (f.model == proto::MODEL_NDT) return "ndt " + std::to_string(f.cells) + " cells";
  char kn[16];
  std::snprintf(kn, sizeof kn, "%.0e", f.stiffness_kn);
  // "1e+04" -> "1e4": the mantissa, then the exponent's digits without sign and zeros.
  const std::string text = kn;
  const auto plus = text.find("e+0");
  const std::string kn_text = plus == std::string::npos ? text : text.substr(0, plus) + "e" + text.substr(plus + 3);
  const std::string sector = f.sector_deg > 0.0 ? " sector " + short_number(f.sector_deg) + " deg" : "";
  return "dem dt=t_col/" + short_number(f.dt_fraction) + " kn=" + kn_text + sector;
}

// Of the sector comparisons, the one that speaks for a job on a disk of radius_mm: per
// angle, the largest measured disk no larger than the job's (or, where every one is
// larger, the smallest, to be listed as not measured there).
std::vector<const MeasuredFidelity*> sectors_for(const std::vector<MeasuredFidelity>& fidelities, double radius_mm) {
  std::map<double, const MeasuredFidelity*> best;
  for (const MeasuredFidelity& f : fidelities) {
    if (!(f.sector_deg > 0.0)) continue;
    const MeasuredFidelity*& b = best[f.sector_deg];
    const bool fits = f.measured_radius_mm <= radius_mm;
    const bool b_fits = b && b->measured_radius_mm <= radius_mm;
    if (!b || (fits && !b_fits) || (fits && f.measured_radius_mm > b->measured_radius_mm) ||
        (!fits && !b_fits && f.measured_radius_mm < b->measured_radius_mm)) {
      b = &f;
    }
  }
  std::vector<const MeasuredFidelity*> out;
  for (auto it = best.rbegin(); it != best.rend(); ++it) out.push_back(it->second);  // widest first
  return out;
}

double csv_number(const std::string& text) {
  if (text.empty() || text == "nan" || text == "NaN") return nan;
  std::size_t used = 0;
  const double v = std::stod(text, &used);
  if (used != text.size()) throw std::invalid_argument("not a number: " + text);
  return v;
}

}  // namespace

// bench/speed_vs_error.csv as measured (bench/RESULTS.md, "Speed against error"); the
// test PlanTable.BuiltInMatchesBenchmarkFile checks that the two agree.
constexpr const char* kMeasuredTable = R"csv(
# bench_speed_vs_error: per-run means; errors relative, against the reference of the row's dimension
label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run,calibration,sector_deg,disk_radius_mm,mu_fixed
dem 2D dt=t_col/40 kn=1e4,dem,2,40,10000,,,,4,702.5,462938,0.591036,7.02596,7.02616,0,0.0545681,0.0864357,0.404727,0,0,4.26165,0.661209,,,,
dem 2D dt=t_col/20 kn=1e4,dem,2,20,10000,,,,3,704.333,214032,0.452354,3.26092,3.26102,0.0334139,0.0498879,0.0426633,0.307156,0.506416,0.241079,0.53286,0.252516,,,,
dem 2D dt=t_col/10 kn=1e4,dem,2,10,10000,,,,3,704.333,113230,0.551192,1.94809,1.94816,0.0317492,0.0535581,0.0579981,0.357123,0.329003,0.117621,0.443932,0.135719,,,,
dem 2D dt=t_col/20 kn=1e5,dem,2,20,100000,,,,3,704.333,674482,0.446445,9.23731,9.23755,0.0486297,0.0639776,0.0512854,0.353638,0.406665,0.126231,0.428341,0.130305,,,,
ndt 2D 20 cells dt=5ms,ndt,2,,,20,5,t0,1,0,200,0,0.000353,0.000352512,0.239594,0.239594,0.0830104,0.396404,0.0396286,0.0205641,0.0396286,0.0205641,points,,,
ndt 2D 40 cells dt=5ms,ndt,2,,,40,5,t0,1,0,200,0,0.000672,0.00067179,0.240044,0.240044,0.0867647,0.404949,0.00380661,0.000549151,0.00380661,0.000549151,points,,,
ndt 2D 80 cells dt=5ms,ndt,2,,,80,5,t0,1,0,200,0,0.001311,0.00131089,0.24019,0.24019,0.0877547,0.407164,0.0152596,0.00602047,0.0152596,0.00602047,points,,,
ndt 2D 160 cells dt=5ms,ndt,2,,,160,5,t0,1,0,200,0,0.00259,0.00259004,0.240227,0.240227,0.0880009,0.407714,0.018108,0.00738069,0.018108,0.00738069,points,,,
ndt 2D 400 cells dt=5ms,ndt,2,,,400,5,t0,1,0,200,0,0.006774,0.00677403,0.240235,0.240235,0.0880704,0.407869,0.0189119,0.00776367,0.0189119,0.00776367,points,,,
ndt 2D 160 cells dt=1.25ms,ndt,2,,,160,1.25,t0,1,0,800,0,0.009598,0.00959769,0.242403,0.242403,0.0875711,0.406126,0.0131355,0.0034554,0.0131355,0.0034554,points,,,
ndt 2D 80 cells dt=5ms profile-calibrated (mu at its bound 2),ndt,2,,,80,5,t0,1,0,200,0,0.001334,0.00133457,0.0877538,0.0877538,6.05477,2.91329,69.0494,6.19816,69.0494,6.19816,profile,,,
ndt 2D 80 cells dt=5ms profile-calibrated (outer 1.5 mm left out of the fit),ndt,2,,,80,5,t0,1,0,200,0,0.00129,0.00129016,0.0987871,0.0987871,0.682573,1.05662,6.89689,1.6107,6.89689,1.6107,profile,,,
dem 3D dt=t_col/20 kn=1e4,dem,3,20,10000,,,,2,3486.5,143462,0.391048,16.8693,16.8699,0,0.0396404,0.0483989,0.360552,0,,0.301258,,,,,1
ndt 3D 20 cells dt=5ms,ndt,3,,,20,5,t0,1,0,100,0,0.000214,0.000213888,0.449031,0.449031,,0.360552,,,,,points,,,1
ndt 3D 80 cells dt=5ms,ndt,3,,,80,5,t0,1,0,100,0,0.000818,0.00081834,0.450753,0.450753,,0.360552,,,,,points,,,1
ndt 3D 400 cells dt=5ms,ndt,3,,,400,5,t0,1,0,100,0,0.004036,0.00403599,0.450867,0.450867,,0.360552,,,,,points,,,1
)csv";

// bench/sector_vs_whole.csv as measured (bench/RESULTS.md, "Periodic sectors against the
// whole pile"); the same test checks it against the file.
constexpr const char* kSectorTable = R"csv(
# bench_speed_vs_error --sectors --sector-radius 15 --sector-duration 0.5 --seeds 3 --reference-seeds 3: the whole pile and periodic sectors; errors relative, against the whole pile's seed mean
label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run,calibration,sector_deg,disk_radius_mm
dem 3D dt=t_col/20 kn=1e4,dem,3,20,10000,,,,3,27786,177660,0.663056,342.839,381.713,0,0.00916328,0.0104235,0.234462,0,0,0.160424,0.0230223,,0,15
dem 3D dt=t_col/20 kn=1e4 sector 180 deg,dem,3,20,10000,,,,3,13742.7,191130,0.770192,175.273,192.182,0.00972772,0.01359,0.00790624,0.22067,0.2415,0.0588252,0.536795,0.106174,,180,15
dem 3D dt=t_col/20 kn=1e4 sector 90 deg,dem,3,20,10000,,,,3,6790.67,179756,0.679721,77.5478,85.3741,0.00947632,0.0152574,0.00729378,0.223144,0.300257,0.0482744,0.344858,0.0550024,,90,15
dem 3D dt=t_col/20 kn=1e4 sector 60 deg,dem,3,20,10000,,,,3,4450.33,174517,0.638057,45.6288,53.6267,0.0244054,0.0295692,0.0151837,0.251105,0.456672,0.0709827,3.48524,0.585143,,60,15
)csv";

PlanModel default_plan_model() { return plan_model_from_csv(std::string(kMeasuredTable) + kSectorTable); }

PlanQuantity plan_quantity_from_name(const std::string& name) {
  if (name == "profile" || name == "h") return PlanQuantity::profile;
  if (name == "c") return PlanQuantity::c;
  if (name == "mu") return PlanQuantity::mu;
  throw std::invalid_argument("quantity " + name + ": allowed profile, c, mu");
}

const char* to_string(PlanQuantity quantity) {
  switch (quantity) {
    case PlanQuantity::profile:
      return "profile";
    case PlanQuantity::c:
      return "c";
    case PlanQuantity::mu:
      return "mu";
  }
  return "?";
}

double estimated_grains(const proto::JobSpec& spec) {
  const double d = spec.grain_diameter_mm();
  const double a = spec.min_diameter_ratio() * d;
  const double R = spec.disk_radius_mm();
  const double slope = spec.initial_slope();
  if (spec.dimension() == 3) {
    const double mean_d3 = (std::pow(d, 4) - std::pow(a, 4)) / (4.0 * (d - a));  // E[D^3], D ~ U[a, d]
    const double grain_volume = std::numbers::pi * mean_d3 / 6.0;
    const double cone_volume = std::numbers::pi * R * R * R * slope / 3.0;
    return spec.fill_fraction() * cone_volume / grain_volume;
  }
  const double mean_d2 = (d * d * d - a * a * a) / (3.0 * (d - a));  // E[D^2]
  const double grain_area = std::numbers::pi * mean_d2 / 4.0;
  const double triangle_area = R * R * slope;  // both flanks
  return spec.fill_fraction() * triangle_area / grain_area;
}

double dem_time_step_s(const proto::JobSpec& spec) {
  const double t_col = dem::collision_time(dem::derive_contact_law(contact_parameters(spec)));
  const units::LabScale scale{spec.grain_diameter_mm(), spec.grain_mass_g(), spec.gravity_mm_s2()};
  return scale.time_to_lab(t_col) / spec.dt_fraction();
}

double dem_steps(const proto::JobSpec& spec, double settle_s) {
  return (settle_s + spec.ramp_s() + spec.duration_s()) / dem_time_step_s(spec);
}

double ndt_steps(const proto::JobSpec& spec) {
  constexpr double solver_step_s = 5e-3;  // ndt::Problem::max_time_step_s
  const double interval = 1.0 / spec.sample_rate_hz();
  const double intervals = std::floor(spec.duration_s() * spec.sample_rate_hz() + 1e-9);
  const double substeps = std::ceil(interval / solver_step_s - 1e-9);
  return intervals * substeps;
}

PlanModel plan_model_from_csv(const std::string& csv) {
  std::stringstream in(csv);
  std::string line;
  std::map<std::string, std::size_t> column;
  PlanModel model;
  double dem_work[2] = {0, 0}, dem_cpu[2] = {0, 0}, ndt_work = 0, ndt_cpu = 0;
  double settle_sum = 0, settle_runs = 0;
  // Sector comparisons: the whole-pile row of each disk radius, and its cost per grain-step.
  struct WholePile {
    MeasuredFidelity errors;
    double cpu_per_grain_step = nan;
  };
  std::map<double, WholePile> whole_pile;
  std::size_t line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    const auto cells = util::split_csv_line(line);
    if (column.empty() || (!cells.empty() && cells[0] == "label")) {
      column.clear();
      for (std::size_t i = 0; i < cells.size(); ++i) column[cells[i]] = i;
      for (const char* needed : {"model", "dimension", "dt_fraction", "stiffness_kn", "cells", "ndt_dt_ms", "runs",
                                 "grains", "steps", "settle_s", "cpu_s", "h_l2_run", "c_err_run", "mu_err_run"}) {
        if (!column.count(needed)) {
          throw std::invalid_argument("speed_vs_error csv line " + std::to_string(line_number) + ": no column " +
                                      needed);
        }
      }
      continue;
    }
    try {
      auto get = [&](const char* name) {
        const std::size_t i = column.at(name);
        if (i >= cells.size()) throw std::invalid_argument(std::string("missing ") + name);
        return cells[i];
      };
      // Columns a table may leave out (older tables have no sectors).
      auto get_optional = [&](const char* name) -> std::string {
        const auto it = column.find(name);
        return it == column.end() || it->second >= cells.size() ? std::string() : cells[it->second];
      };
      MeasuredFidelity f;
      const std::string model_name = get("model");
      if (model_name != "dem" && model_name != "ndt") throw std::invalid_argument("model " + model_name);
      f.model = model_name == "dem" ? proto::MODEL_DEM : proto::MODEL_NDT;
      f.dimension = static_cast<std::uint32_t>(csv_number(get("dimension")));
      if (f.dimension != 2 && f.dimension != 3) throw std::invalid_argument("dimension " + get("dimension"));
      const double runs = csv_number(get("runs"));
      const double work = csv_number(get("grains")) * csv_number(get("steps"));
      const double cpu = csv_number(get("cpu_s"));
      f.profile_error = csv_number(get("h_l2_run"));
      f.c_error = csv_number(get("c_err_run"));
      f.mu_error = csv_number(get("mu_err_run"));
      const double disk_radius_mm = csv_number(get_optional("disk_radius_mm"));
      if (std::isfinite(disk_radius_mm)) {
        // A sector comparison on one disk.
        if (f.model != proto::MODEL_DEM || f.dimension != 3) throw std::invalid_argument("a sector comparison is 3D DEM");
        const double sector_deg = csv_number(get_optional("sector_deg"));
        const double cpu_per_grain_step = cpu / work;
        if (!(sector_deg > 0.0)) {
          whole_pile[disk_radius_mm] = WholePile{f, cpu_per_grain_step};
          continue;
        }
        const auto reference = whole_pile.find(disk_radius_mm);
        if (reference == whole_pile.end()) {
          throw std::invalid_argument("sector row before the whole pile's row on its disk");
        }
        f.dt_fraction = csv_number(get("dt_fraction"));
        f.stiffness_kn = csv_number(get("stiffness_kn"));
        f.sector_deg = sector_deg;
        f.measured_radius_mm = disk_radius_mm;
        f.profile_bias = csv_number(get("h_l2_mean"));
        f.c_bias = csv_number(get("c_err_mean"));
        f.mu_bias = csv_number(get("mu_err_mean"));
        f.profile_spread = reference->second.errors.profile_error;
        f.c_spread = reference->second.errors.c_error;
        f.mu_spread = reference->second.errors.mu_error;
        f.relative_grain_step_cost = cpu_per_grain_step / reference->second.cpu_per_grain_step;
        if (!std::isfinite(csv_number(get("c")))) {
          // The free fit failed; its mu is then the repose slope (SPEC §8), not a fit.
          f.c_error = f.mu_error = f.c_bias = f.mu_bias = nan;
        }
        model.fidelities.push_back(f);
        continue;
      }
      if (f.model == proto::MODEL_DEM) {
        f.dt_fraction = csv_number(get("dt_fraction"));
        f.stiffness_kn = csv_number(get("stiffness_kn"));
        dem_work[f.dimension - 2] += runs * work;
        dem_cpu[f.dimension - 2] += runs * cpu;
        settle_sum += runs * csv_number(get("settle_s"));
        settle_runs += runs;
      } else {
        // Only the solver's own step (5 ms) is a fidelity a JobSpec can ask for, and only
        // the calibration that --calibrated-from does by default (the pooled point fit);
        // the rows calibrated on the whole profile answer another question (docs/plan.md).
        if (std::abs(csv_number(get("ndt_dt_ms")) - 5.0) > 1e-9) continue;
        const std::string calibration = get_optional("calibration");
        if (!calibration.empty() && calibration != "points") continue;
        f.cells = static_cast<std::uint32_t>(csv_number(get("cells")));
        ndt_work += runs * csv_number(get("cells")) * csv_number(get("steps"));
        ndt_cpu += runs * cpu;
      }
      model.fidelities.push_back(f);
    } catch (const std::exception& e) {
      throw std::invalid_argument("speed_vs_error csv line " + std::to_string(line_number) + ": " + e.what());
    }
  }
  model.rates.dem_grain_steps_per_s_2d = dem_cpu[0] > 0 ? dem_work[0] / dem_cpu[0] : nan;
  model.rates.dem_grain_steps_per_s_3d = dem_cpu[1] > 0 ? dem_work[1] / dem_cpu[1] : nan;
  model.rates.ndt_cell_steps_per_s = ndt_cpu > 0 ? ndt_work / ndt_cpu : nan;
  model.rates.dem_settle_s = settle_runs > 0 ? settle_sum / settle_runs : 0.0;
  return model;
}

Plan make_plan(const proto::JobSpec& spec, PlanQuantity quantity, double tolerance, const PlanModel& model) {
  Plan plan;
  plan.quantity = quantity;
  plan.tolerance = tolerance;
  // For the question: one run's error, a sector's bias and the whole pile's spread.
  const auto pick = [&](const MeasuredFidelity& f) {
    switch (quantity) {
      case PlanQuantity::profile:
        return std::array<double, 3>{f.profile_error, f.profile_bias, f.profile_spread};
      case PlanQuantity::c:
        return std::array<double, 3>{f.c_error, f.c_bias, f.c_spread};
      case PlanQuantity::mu:
        return std::array<double, 3>{f.mu_error, f.mu_bias, f.mu_spread};
    }
    return std::array<double, 3>{nan, nan, nan};
  };
  const auto dem_estimate = [&](FidelityEstimate& e, const MeasuredFidelity& f) {
    e.spec.set_dt_fraction(f.dt_fraction);
    e.spec.set_stiffness_kn(f.stiffness_kn);
    e.spec.set_sector_deg(f.sector_deg);
    const double settle_s = std::min(model.rates.dem_settle_s, spec.settle_max_s());
    // A sector holds sector_deg / 360 of the pile's grains (less the post's few).
    const double share = f.sector_deg > 0.0 ? f.sector_deg / 360.0 : 1.0;
    e.work = share * estimated_grains(e.spec) * dem_steps(e.spec, settle_s);
    e.wall_s = e.work * f.relative_grain_step_cost /
               (f.dimension == 3 ? model.rates.dem_grain_steps_per_s_3d : model.rates.dem_grain_steps_per_s_2d);
  };
  std::vector<const MeasuredFidelity*> rows;
  for (const MeasuredFidelity& f : model.fidelities) {
    if (f.dimension == spec.dimension() && !(f.sector_deg > 0.0)) rows.push_back(&f);
  }
  if (spec.dimension() == 3) {
    for (const MeasuredFidelity* f : sectors_for(model.fidelities, spec.disk_radius_mm())) rows.push_back(f);
  }
  for (const MeasuredFidelity* row : rows) {
    const MeasuredFidelity& f = *row;
    FidelityEstimate e;
    e.fidelity = f;
    e.label = label_of(f);
    e.spec = spec;
    e.spec.set_model(f.model);
    if (f.model == proto::MODEL_DEM) {
      dem_estimate(e, f);
    } else {
      e.spec.set_sector_deg(0);
      e.spec.set_ndt_cells(f.cells);
      e.work = static_cast<double>(f.cells) * ndt_steps(e.spec);
      e.wall_s = e.work / model.rates.ndt_cell_steps_per_s;
      e.note = "needs c and mu (--calibrated-from a DEM job)";
    }
    const auto [error, bias, spread] = pick(f);
    e.error = error;
    if (f.model == proto::MODEL_NDT && quantity != PlanQuantity::profile) {
      e.applicable = false;
      e.note = std::string("takes ") + to_string(quantity) + " as an input; cannot measure it";
    }
    if (e.applicable && !std::isfinite(e.error)) {
      e.applicable = false;
      e.note = f.sector_deg > 0.0 ? "its fit failed on the R = " + short_number(f.measured_radius_mm) + " mm disk"
                                  : "error not measured";
    }
    if (e.applicable && f.sector_deg > 0.0) {
      const std::string where = "R = " + short_number(f.measured_radius_mm) + " mm";
      if (f.measured_radius_mm > spec.disk_radius_mm()) {
        e.applicable = false;
        e.note = "measured only on disks of " + where + " and larger";
      } else if (!(bias <= spread)) {
        e.applicable = false;
        char text[160];
        std::snprintf(text, sizeof text, "off the whole pile by %.2g, beyond its seed spread %.2g (%s)", bias, spread,
                      where.c_str());
        e.note = text;
      } else {
        e.note = "a periodic sector; within the whole pile's seed spread at " + where;
      }
    }
    if (f.sector_deg > 0.0) {
      try {
        validate(e.spec);
      } catch (const std::invalid_argument& invalid) {
        e.applicable = false;
        e.note = invalid.what();
      }
    }
    plan.estimates.push_back(e);
  }
  for (std::size_t i = 0; i < plan.estimates.size(); ++i) {
    const FidelityEstimate& e = plan.estimates[i];
    if (!e.applicable || !(e.error <= tolerance) || !std::isfinite(e.wall_s)) continue;
    if (!plan.choice || e.wall_s < plan.estimates[*plan.choice].wall_s) plan.choice = i;
  }
  return plan;
}

}  // namespace pileflow::job

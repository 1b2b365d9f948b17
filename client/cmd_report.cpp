// pileflow report: a study's table (as `pileflow table --mu`) and its figures, drawn from
// the jobs in the store, written as DIR/report.md with PNG files beside it.
#include <algorithm>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "client/cmd_common.h"
#include "client/command.h"
#include "client/plotting.h"
#include "client/study_plots.h"
#include "client/study_table.h"
#include "core/analysis/fits.h"
#include "core/analysis/result_schema.h"
#include "core/job/outputs.h"

namespace pileflow::client {
namespace {

struct ReportOptions {
  CommonOptions common;
  std::string by, out, mu = "pooled", preset;
  std::optional<double> reference_slope;
  unsigned dimension = 0;
};

struct JobData {
  std::int64_t id = 0;
  double v_vib_mm_s = std::nan("");
  double min_h_mm = 0.0;  // the job's own fits refuse thinner points (2 grain diameters)
  std::vector<analysis::MeasurementRow> measurements;  // typed, as the store holds them
  std::optional<Csv> velocity_profiles;
};

// One group of the table with its jobs' stored files.
struct Condition {
  std::string title;  // "amplitude_mm=0.04" ("all" without --by)
  const nlohmann::json* row = nullptr;
  std::vector<JobData> jobs;
  double value(const std::string& name) const {
    return (*row)[name].is_number() ? (*row)[name].get<double>() : std::nan("");
  }
};

struct Figure {
  std::string file, title, caption;
};

struct Report {
  std::vector<Figure> figures;
  std::vector<std::pair<std::string, std::string>> skipped;  // file, why
};

double at(const std::vector<double>& row, int column) { return row[static_cast<std::size_t>(column)]; }

// The law per unit c v_vib, s/(mu² - s²), as gnuplot text.
std::string shape(double mu) { return "x/(" + number(mu) + "**2-x**2)"; }

// Whether the fits admit this row's velocity (analysis::refusal_of, as the job's own fits
// and the table do; s >= mu is left to the curve).
bool admitted(const JobData& job, const analysis::MeasurementRow& row, double analysis::MeasurementRow::*velocity) {
  analysis::TransportPoint p;
  p.slope = row.slope;
  p.h_mm = row.h_mm;
  p.velocity_mm_s = row.*velocity;
  p.slope_window_lowest_h_mm = row.slope_window_lowest_h_mm;
  return !analysis::refusal_of(p, job.min_h_mm, std::nan(""));
}

// Points of every condition against the slope, y = f(row, condition) per measurement
// row, with a curve per condition: one PNG; skipped (with why) when there are no points.
// With `velocity` named, rows the fits refuse for it are drawn apart, in grey.
void slope_figure(const std::vector<Condition>& conditions, const fs::path& out, Report& report,
                  const Figure& figure, const std::string& y_label, double analysis::MeasurementRow::*velocity,
                  const std::function<double(const JobData&, const analysis::MeasurementRow&, const Condition&)>& y,
                  const std::function<std::string(const Condition&)>& curve) {
  DataFile data(out / (fs::path(figure.file).stem().string() + ".dat"));
  DataFile refused(out / (fs::path(figure.file).stem().string() + "_refused.dat"));
  double s_max = 0, mu_min = 2, y_max = 0;
  for (const auto& condition : conditions) {
    data.next_block(condition.title);
    const double mu = condition.value("mu");
    if (std::isfinite(mu)) mu_min = std::min(mu_min, mu);
    for (const auto& job : condition.jobs) {
      for (const auto& row : job.measurements) {
        const double s = row.slope;
        if (!(s > 0)) continue;
        const double value = y(job, row, condition);
        if (!std::isfinite(value)) continue;
        s_max = std::max(s_max, s);
        if (velocity != nullptr && !admitted(job, row, velocity)) {
          refused.point({s, value});
        } else {
          data.point({s, value});
          y_max = std::max(y_max, value);
        }
      }
    }
  }
  if (refused.points() > 0) refused.save();
  if (data.points() == 0) {
    report.skipped.emplace_back(figure.file, "no job has a finite point for it");
    return;
  }
  data.save();
  const double x_max = std::min(0.98 * mu_min, 1.25 * s_max);
  std::string script = "set terminal pngcairo noenhanced size 1000,700\nset grid\n";
  script += header(out / figure.file, figure.title, "slope |grad h|", y_label);
  // y up to a fifth above the admitted points; refused ones beyond that are cut off.
  script += "set xrange [0:" + number(x_max) + "]\nset yrange [0:" + (y_max > 0 ? number(1.2 * y_max) : "*") +
            "]\nplot ";
  const auto titles = data.titles();
  std::vector<std::string> curves;
  for (std::size_t i = 0; i < titles.size(); ++i) {
    curves.push_back(quoted(data.path().string()) + " index " + std::to_string(i) + " using 1:2 with points pt 7 ps 0.6 lc " +
                     std::to_string(i + 1) + " title " + quoted(titles[i]));
  }
  if (refused.points() > 0) {
    curves.push_back(quoted(refused.path().string()) + " using 1:2 with points pt 6 ps 0.6 lc rgb 'grey' title " +
                     quoted("refused by the fits (" + std::to_string(refused.points()) + ": thin pile or slope window)"));
  }
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    const std::string text = curve(conditions[c]);
    if (text.empty()) continue;
    const auto index = std::find(titles.begin(), titles.end(), conditions[c].title) - titles.begin();
    curves.push_back("[0:" + number(x_max) + "] " + text + " with lines lw 2 lc " + std::to_string(index + 1) +
                     " notitle");
  }
  for (std::size_t i = 0; i < curves.size(); ++i) script += (i ? ", " : "") + curves[i];
  script += "\n";
  const fs::path script_path = out / (fs::path(figure.file).stem().string() + ".gp");
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  report.figures.push_back(figure);
}

// One panel per condition (at most kPanels): the velocity profile of its first job that
// has one, at the middle of the measurement rows with an exponential fit, with that fit.
void profile_figure(const std::vector<Condition>& conditions, const fs::path& out, Report& report) {
  constexpr std::size_t kPanels = 12;
  const std::string file = "velocity_profiles.png";
  DataFile data(out / "velocity_profiles.dat");
  std::string panels;
  std::size_t count = 0, block = 0;
  for (const auto& condition : conditions) {
    if (count == kPanels) break;
    for (const auto& job : condition.jobs) {
      if (!job.velocity_profiles) continue;
      std::vector<const analysis::MeasurementRow*> fitted;
      for (const auto& row : job.measurements) {
        if (std::isfinite(row.v_t0_mm_s) && row.h_s_mm > 0) fitted.push_back(&row);
      }
      if (fitted.empty()) continue;
      const auto& chosen = *fitted[fitted.size() / 2];
      const Csv& p = *job.velocity_profiles;
      const int pr = p.column("r_mm"), pt = p.column("t_a_s"), depth = p.column("depth_mm"),
                velocity = p.column({"v_mm_s", "velocity_mm_s"});
      // The profile at that radius whose window starts nearest the row's time.
      double best = std::nan("");
      for (const auto& row : p.rows) {
        if (std::abs(at(row, pr) - chosen.r_mm) > 1e-6) continue;
        if (!std::isfinite(best) || std::abs(at(row, pt) - chosen.t_s) < std::abs(best - chosen.t_s)) best = at(row, pt);
      }
      if (!std::isfinite(best)) continue;
      data.next_block(condition.title);
      const std::size_t before = data.points();
      for (const auto& row : p.rows) {
        if (std::abs(at(row, pr) - chosen.r_mm) <= 1e-6 && at(row, pt) == best) data.point({at(row, depth), at(row, velocity)});
      }
      if (data.points() == before) continue;
      panels += "set title " + quoted(condition.title + ": job " + std::to_string(job.id) + ", r = " + label(chosen.r_mm) +
                                      " mm, t = " + label(chosen.t_s) + " s") +
                "\nplot " + quoted(data.path().string()) + " index " + std::to_string(block++) +
                " using 1:2 with points pt 7 title 'measured', " + number(chosen.v_t0_mm_s) + "*exp(-x/" +
                number(chosen.h_s_mm) + ") with lines lw 2 title " +
                quoted("fit: v_t0 " + label(chosen.v_t0_mm_s) + " mm/s, h_s " + label(chosen.h_s_mm) + " mm") +
                "\n";
      ++count;
      break;
    }
  }
  if (count == 0) {
    report.skipped.emplace_back(file, "no job stored a velocity profile with an exponential fit");
    return;
  }
  data.save();
  const std::size_t columns = std::min<std::size_t>(count, 3), lines = (count + columns - 1) / columns;
  std::string script = "set terminal pngcairo noenhanced size " + std::to_string(560 * columns) + "," +
                       std::to_string(340 * lines + 60) + "\nset grid\nset output " + quoted((out / file).string()) +
                       "\nset xlabel 'depth below the surface (mm)'\nset ylabel 'outward velocity (mm/s)'\n"
                       "set key top right font ',9'\nset multiplot layout " + std::to_string(lines) + "," +
                       std::to_string(columns) + " title 'velocity profiles with their exponential fits'\n" + panels +
                       "unset multiplot\n";
  const fs::path script_path = out / "velocity_profiles.gp";
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  report.figures.push_back({file, "Velocity profiles",
                            "One profile per condition (its first job with one, the middle of its fitted rows), with "
                            "the fit v(z) = v_t0 exp(-z/h_s) stored in its measurements (z: depth below the surface)."});
}

// The study-table figures (plot_study_value); a value no group has is skipped.
void value_figure(const nlohmann::json& table, const std::string& value, const std::string& field, const fs::path& out,
                  Report& report, const std::string& caption) {
  try {
    const fs::path png = plot_study_value(table, value, field, out);
    report.figures.push_back({png.filename().string(), value + " against " + field, caption});
  } catch (const std::runtime_error& e) {
    report.skipped.emplace_back("table_" + value + "_by_" + field + ".png", e.what());
  }
}

std::string command_text(const ReportOptions& o) {
  std::string text = "pileflow report --by " + o.by + " --out " + o.out + " --mu " + o.mu;
  if (!o.preset.empty()) text += " --preset " + o.preset;
  if (o.reference_slope) text += " --reference-slope " + label(*o.reference_slope);
  if (o.dimension) text += " --dimension " + std::to_string(o.dimension);
  return text;
}

int write_report(const ReportOptions& options) {
  const fs::path out(options.out);
  fs::create_directories(out);
  Connection connection(options.common.resolved());
  const auto by = split_commas(options.by);
  const auto table = fetch_study_table(connection, {by, options.preset, options.mu, options.reference_slope, options.dimension});
  std::vector<Condition> conditions;
  for (const auto& row : table["rows"]) {
    Condition condition;
    for (const auto& field : by) {
      condition.title += (condition.title.empty() ? "" : " ") + field + "=" + row["key"][field].get<std::string>();
    }
    if (condition.title.empty()) condition.title = "all";
    condition.row = &row;
    for (const auto& id : row["jobs"]) {
      const auto reply = fetch_export(options.common, id.get<std::int64_t>());
      JobData job;
      job.id = id.get<std::int64_t>();
      const auto settings = job::analysis_options(reply.jobs(0).spec(), reply.jobs(0).result().repose_slope());
      job.v_vib_mm_s = settings.v_vib_mm_s;
      job.min_h_mm = settings.min_h_grains * settings.grain_d_mm;
      const auto& files = reply.files();
      job.measurements = analysis::schema::from_table(reply.jobs(0).result().measurements());
      if (job.measurements.empty()) continue;  // nothing to draw (the table's note says so)
      if (auto p = files.find("velocity_profiles.csv"); p != files.end()) job.velocity_profiles = Csv::parse(p->second);
      condition.jobs.push_back(std::move(job));
    }
    conditions.push_back(std::move(condition));
  }

  Report report;
  slope_figure(conditions, out, report,
               {"v_bar_vs_slope.png", "v_bar / v_vib against slope, every condition, with its fit c s/(mu² - s²)",
                "Each job's depth-averaged velocity scaled by its v_vib = A 2 pi f; the lines are the NDT law with "
                "each condition's c and the table's mu."},
               "v_bar / v_vib", &analysis::MeasurementRow::v_bar_mm_s,
               [&](const JobData& job, const analysis::MeasurementRow& row, const Condition&) {
                 return row.v_bar_mm_s / job.v_vib_mm_s;
               },
               [](const Condition& c) {
                 return std::isfinite(c.value("c")) && std::isfinite(c.value("mu")) ? number(c.value("c")) + "*" + shape(c.value("mu"))
                                                                                   : std::string();
               });
  slope_figure(conditions, out, report,
               {"collapse.png", "v_bar / (c v_vib) against slope: the collapse onto s/(mu² - s²)",
                "The same points divided by their condition's c as well: with one mu for all conditions they fall on "
                "one curve, s/(mu² - s²)."},
               "v_bar / (c v_vib)", &analysis::MeasurementRow::v_bar_mm_s,
               [&](const JobData& job, const analysis::MeasurementRow& row, const Condition& condition) {
                 return row.v_bar_mm_s / (condition.value("c") * job.v_vib_mm_s);
               },
               [](const Condition& c) { return std::isfinite(c.value("mu")) ? shape(c.value("mu")) : std::string(); });
  for (const auto& field : by) {
    value_figure(table, "c", field, out, report, "c with the table's mu; left bar its fit error, right bar the bootstrap over jobs.");
    value_figure(table, "c0", field, out, report, "c_0 of the surface velocity with the same mu; both errors.");
  }
  slope_figure(conditions, out, report,
               {"v_t0_vs_slope.png", "v_t0 / v_vib against slope, with c_0 s/(mu² - s²)",
                "The surface velocity of the exponential fits, scaled by v_vib, and each condition's c_0 law."},
               "v_t0 / v_vib", &analysis::MeasurementRow::v_t0_mm_s,
               [&](const JobData& job, const analysis::MeasurementRow& row, const Condition&) {
                 return row.v_t0_mm_s / job.v_vib_mm_s;
               },
               [](const Condition& c) {
                 return std::isfinite(c.value("c0")) && std::isfinite(c.value("mu")) ? number(c.value("c0")) + "*" + shape(c.value("mu"))
                                                                                    : std::string();
               });
  slope_figure(conditions, out, report,
               {"h_s_over_h_vs_slope.png", "h_s / h against slope, with a s",
                "The fluidised layer's share of the pile and each condition's fit h_s/h = a s."},
               "h_s / h", nullptr,
               [&](const JobData&, const analysis::MeasurementRow& row, const Condition&) {
                 return row.h_s_mm / row.h_mm;
               },
               [](const Condition& c) { return std::isfinite(c.value("a")) ? number(c.value("a")) + "*x" : std::string(); });
  profile_figure(conditions, out, report);
  if (!by.empty()) {
    value_figure(table, "mu_free", by.front(), out, report,
                 "Each condition's own free fit of mu (c and mu free, 0.95+ correlated) beside the mu the table uses.");
  }

  std::string md = "# Study report\n\nCommand: `" + command_text(options) + "`\n\n";
  md += study_mu_line(table, 6) + "; v_bar_ref at slope " + label(table["reference_slope"].get<double>()) +
        "; bootstrap over jobs: " + std::to_string(table["bootstrap_samples"].get<int>()) + " resamples.\n\n";
  md += "## Table\n\n" + study_markdown(table, 6) + "\n```\n" + study_legend() + "```\n\n";
  md += "## Jobs per condition\n\n| condition | n jobs | jobs |\n|---|---|---|\n";
  for (const auto& condition : conditions) {
    std::string ids;
    for (const auto& id : (*condition.row)["jobs"]) ids += (ids.empty() ? "" : ", ") + std::to_string(id.get<std::int64_t>());
    md += "| " + condition.title + " | " + std::to_string((*condition.row)["jobs"].size()) + " | " + ids + " |\n";
  }
  md += "\n## Figures\n\n";
  for (const auto& figure : report.figures) {
    md += "### " + figure.title + "\n\n![" + figure.title + "](" + figure.file + ")\n\n" + figure.caption + "\n\n";
  }
  if (!report.skipped.empty()) {
    md += "Not drawn:\n\n";
    for (const auto& [file, why] : report.skipped) md += "- " + file + ": " + why + "\n";
  }
  {
    std::ofstream file(out / "report.md");
    file << md;
    if (!file) throw std::runtime_error("cannot write " + (out / "report.md").string());
  }

  if (options.common.json) {
    nlohmann::json figures = nlohmann::json::array(), skipped = nlohmann::json::array();
    for (const auto& f : report.figures) figures.push_back((out / f.file).string());
    for (const auto& [file, why] : report.skipped) skipped.push_back({{"png", file}, {"why", why}});
    std::cout << nlohmann::json{{"report", (out / "report.md").string()}, {"png", figures}, {"skipped", skipped}}.dump()
              << "\n";
  } else {
    std::cout << (out / "report.md").string() << "\n";
    for (const auto& f : report.figures) std::cout << (out / f.file).string() << "\n";
    for (const auto& [file, why] : report.skipped) std::cout << "skipped " << file << ": " << why << "\n";
  }
  return kExitOk;
}

void register_report(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ReportOptions>();
  auto* command = app.add_subcommand(
      "report", "a study's table (as pileflow table --mu) and figures from the stored jobs: DIR/report.md and PNGs");
  command->add_option("--by", options->by, "spec fields that define the conditions, e.g. amplitude_mm,restitution")
      ->required();
  command->add_option("--out", options->out, "directory for report.md and the figures")->required();
  command->add_option("--mu", options->mu, "pooled (default), repose or a number in (0, 2), as for pileflow table")
      ->capture_default_str();
  command->add_option("--preset", options->preset, "only jobs built from this preset");
  command->add_option("--reference-slope", options->reference_slope, "where v_bar_ref is reported (default 0.2)");
  command->add_option("--dimension", options->dimension, "only jobs of this dimension (2 or 3)");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] { run_guarded(exit_code, [&] { return write_report(*options); }); });
}

const RegisterCommand report_command(register_report);

}  // namespace
}  // namespace pileflow::client

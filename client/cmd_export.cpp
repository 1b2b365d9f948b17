// pileflow export / plot: a job's stored files, and PNG plots of them (drawn by gnuplot).

#include <algorithm>
#include <cmath>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "client/cmd_common.h"
#include "client/command.h"
#include "client/plotting.h"
#include "client/snapshot_files.h"
#include "client/study_plots.h"
#include "client/study_table.h"
#include "core/analysis/lab_file.h"
#include "core/analysis/result_schema.h"
#include "core/job/spec.h"

namespace pileflow::client {
namespace {

fs::path write_files(const proto::Reply& reply, const fs::path& out) {
  fs::create_directories(out);
  for (const auto& [name, content] : reply.files()) {
    if (name.find('/') != std::string::npos || name.empty() || name[0] == '.') {
      throw std::runtime_error("refusing to write a file named " + name);
    }
    std::ofstream file(out / name, std::ios::binary);
    file << content;
    if (!file) throw std::runtime_error("cannot write " + (out / name).string());
  }
  std::ofstream job(out / "job.json");
  job << job_json(reply.jobs(0), true).dump(2) << "\n";
  // The run's summary, as `pileflow run --out` writes it.
  if (const auto& summary = reply.jobs(0).result().summary_json(); !summary.empty()) {
    const auto parsed = nlohmann::json::parse(summary, nullptr, false);
    std::ofstream(out / "summary.json") << (parsed.is_discarded() ? summary : parsed.dump(2)) << "\n";
  }
  return out;
}

// A time in a legend: as many decimals as the smallest gap between the times shown needs
// (0.041 s: two), at most three, never exponents; a time within a thousandth of that gap
// of 0 reads 0.
std::string time_label(double t, double gap) {
  int decimals = 0;
  while (decimals < 3 && gap < std::pow(10.0, -decimals) * 0.999) ++decimals;
  if (std::fabs(t) < 1e-3 * std::max(gap, 1e-9)) t = 0;
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "t = %.*f s", decimals, t);
  return buffer;
}

// The smallest gap between consecutive times (1 for fewer than two).
double smallest_gap(const std::vector<double>& times) {
  double gap = 1.0;
  bool first = true;
  for (std::size_t i = 1; i < times.size(); ++i) {
    const double d = std::fabs(times[i] - times[i - 1]);
    if (d > 0 && (first || d < gap)) gap = d, first = false;
  }
  return gap;
}

struct FitView {
  double value = std::nan("");
  double error = std::nan("");
  double r_squared = std::nan("");
  std::uint32_t points = 0;
  FitStatus status;
  bool found = false;
};

FitView fit_view(const proto::Result& result, const std::string& fit, const std::string& parameter) {
  FitView view;
  for (const auto& f : result.fits()) {
    if (f.name() != fit) continue;
    view.found = true;
    view.status = fit_status(f);
    view.r_squared = f.r_squared();
    view.points = f.points_used();
    for (const auto& p : f.parameters()) {
      if (p.name() == parameter) view.value = p.value(), view.error = p.std_error();
    }
  }
  return view;
}

// "c = 0.0835 ± 0.0041, R² = 0.93, 12 points" for a legend, with the flag of a poor fit.
std::string fit_text(const std::string& name, const FitView& fit) {
  std::string text = name + " = " + label(fit.value) + " ± " + label(fit.error) + ", R² = " + label(fit.r_squared) +
                     ", " + std::to_string(fit.points) + " points";
  if (fit.status.poor()) text += " (POOR FIT: R² < 0)";
  return text;
}

// Fewer points than this and no fit: the plot says nothing and is skipped.
constexpr std::size_t kMinPlotPoints = 3;

struct Plots {
  std::vector<std::string> png;
  std::vector<std::pair<std::string, std::string>> skipped;  // name, why
};

Plots plot_job(const proto::Reply& reply, const fs::path& out) {
  const auto& job = reply.jobs(0);
  const auto& result = job.result();
  const std::string of_job = ", job " + std::to_string(job.id());
  const auto measurements = analysis::schema::from_table(result.measurements());
  // One data file per plot: a row enters where its two numbers are finite.
  DataFile bulk(out / "v_bar.dat"), surface(out / "v_t0.dat"), layer(out / "h_s_over_h.dat");
  for (auto* data : {&bulk, &surface, &layer}) data->next_block("measured");
  for (const auto& row : measurements) {
    bulk.point({row.slope, row.v_bar_mm_s});
    surface.point({row.slope, row.v_t0_mm_s});
    layer.point({row.slope, row.h_s_mm / row.h_mm});
  }
  for (auto* data : {&bulk, &surface, &layer}) data->save();

  const double v_vib = job::v_vib_mm_s(job.spec());
  const FitView c = fit_view(result, "ndt_bulk", "c"), mu_fit = fit_view(result, "ndt_bulk", "mu");
  const FitView c0 = fit_view(result, "ndt_surface", "c0"), a = fit_view(result, "layer", "a");
  const double mu = mu_fit.value;
  auto ndt = [&](double coefficient) {
    return number(coefficient) + "*" + number(v_vib) + "/" + number(mu) + "**2 * x/(1-(x/" + number(mu) +
           ")**2)";
  };
  std::string script = "set terminal pngcairo noenhanced size 1000,640\nset grid\n";
  Plots plots;
  auto add = [&](const std::string& name) {
    plots.png.push_back((out / name).string());
    return out / name;
  };
  const bool have_mu = c.status.ok && std::isfinite(mu) && mu > 0;
  double largest_slope = 0;
  for (const auto& row : measurements) {
    if (std::isfinite(row.slope)) largest_slope = std::max(largest_slope, row.slope);
  }
  // x from 0 to a quarter past the largest measured slope (short of mu, where the model
  // diverges), y from 0: the data and the fit where there is data.
  const double x_max = have_mu ? std::min(0.98 * mu, 1.25 * largest_slope) : 1.25 * largest_slope;
  const std::string slope_axes =
      (x_max > 0 ? "set xrange [0:" + number(x_max) + "]\n" : std::string("set xrange [0:*]\n")) + "set yrange [0:*]\n";
  // A scatter with its fit; skipped where it has too few points and no fit to show.
  auto slope_plot = [&](const std::string& name, const DataFile& data, const std::string& title,
                        const std::string& y, bool fitted, const std::string& curve, const std::string& fit_label,
                        const std::string& why_not) {
    if (data.points() == 0 || (data.points() < kMinPlotPoints && !fitted)) {
      plots.skipped.emplace_back(name, std::to_string(data.points()) + " points" +
                                           (fitted ? "" : ", no fit" + (why_not.empty() ? "" : " (" + why_not + ")")));
      return;
    }
    script += header(add(name), title + of_job + (fitted ? "" : " - NOT FITTED: " + why_not), "slope |grad h|", y);
    script += slope_axes + "plot " + quoted(data.path().string()) + " using 1:2 with points pt 7 title " +
              quoted("measured (" + std::to_string(data.points()) + ")");
    if (fitted) script += ", " + curve + " with lines lw 2 title " + quoted(fit_label);
    script += "\nset autoscale\n";
  };
  slope_plot("v_bar_vs_slope.png", bulk, "depth-averaged velocity", "v_bar (mm/s)", have_mu,
             "[0:" + number(x_max) + "] " + ndt(c.value),
             "NDT " + fit_text("c", c) + ", mu = " + label(mu) + " ± " + label(mu_fit.error), c.status.flag());
  slope_plot("surface_velocity_vs_slope.png", surface, "surface velocity", "v_t0 (mm/s)",
             have_mu && c0.status.ok, "[0:" + number(x_max) + "] " + ndt(c0.value), "NDT " + fit_text("c0", c0),
             !c0.status.ok ? c0.status.flag() : "no mu");
  slope_plot("h_s_over_h_vs_slope.png", layer, "fluidised layer", "h_s / h", a.status.ok, number(a.value) + "*x",
             fit_text("a", a), a.status.flag());

  if (auto it = reply.files().find("velocity_profiles.csv"); it != reply.files().end()) {
    const Csv profiles = Csv::parse(it->second);
    const auto r = static_cast<std::size_t>(profiles.column("r_mm")), t = static_cast<std::size_t>(profiles.column("t_a_s"));
    const auto depth = static_cast<std::size_t>(profiles.column("depth_mm"));
    const auto velocity = static_cast<std::size_t>(profiles.column({"v_mm_s", "velocity_mm_s"}));
    // One panel per radius; at most kCurves times in each, spread over the run.
    constexpr std::size_t kCurves = 6;
    std::map<double, std::map<double, std::vector<std::pair<double, double>>>> by_radius;
    for (const auto& row : profiles.rows) by_radius[row[r]][row[t]].emplace_back(row[velocity], row[depth]);
    DataFile data(out / "velocity_profiles.dat");
    std::vector<std::pair<double, std::vector<std::string>>> panels;  // radius, titles of its blocks
    std::size_t block = 0;
    std::string panel_script;
    for (const auto& [radius, times] : by_radius) {
      std::vector<double> keys;
      for (const auto& [time, points] : times) keys.push_back(time);
      std::vector<std::size_t> picks;
      for (std::size_t k = 0; k < std::min(kCurves, keys.size()); ++k) {
        const std::size_t pick = keys.size() <= kCurves ? k : k * (keys.size() - 1) / (kCurves - 1);
        if (picks.empty() || picks.back() != pick) picks.push_back(pick);
      }
      std::vector<double> shown;
      for (auto pick : picks) shown.push_back(keys[pick]);
      const double gap = smallest_gap(shown);
      std::vector<std::string> plotted;
      for (auto pick : picks) {
        const auto& points = times.at(keys[pick]);
        std::size_t before = data.points();
        data.next_block("");
        for (const auto& [v, d] : points) data.point({v, d});
        if (data.points() == before) continue;
        plotted.push_back("index " + std::to_string(block++) + " using 1:2 with linespoints title " +
                          quoted(time_label(keys[pick], gap)));
      }
      if (plotted.empty()) continue;
      panel_script += "set title " + quoted("r = " + label(radius) + " mm" +
                                            (keys.size() > kCurves ? " (" + std::to_string(plotted.size()) + " of " +
                                                                         std::to_string(keys.size()) + " times)"
                                                                   : "")) +
                      "\nplot ";
      for (std::size_t i = 0; i < plotted.size(); ++i) {
        panel_script += std::string(i ? ", " : "") + quoted(data.path().string()) + " " + plotted[i];
      }
      panel_script += "\n";
      panels.push_back({radius, plotted});
    }
    data.save();
    if (!panels.empty()) {
      const fs::path png = add("velocity_profiles.png");
      script += "set terminal pngcairo noenhanced size 1000," + std::to_string(160 + 320 * panels.size()) + "\n";
      script += "set output " + quoted(png.string()) + "\nset xlabel 'outward velocity (mm/s)'\n"
                "set ylabel 'depth below the surface (mm)'\nset key outside right top vertical\nset yrange [*:*] reverse\n";
      script += "set multiplot layout " + std::to_string(panels.size()) + ",1 title " +
                quoted("velocity profiles" + of_job) + "\n" + panel_script + "unset multiplot\n";
      script += "set yrange [*:*] noreverse\nset terminal pngcairo noenhanced size 1000,640\n";
    } else {
      plots.skipped.emplace_back("velocity_profiles.png", "no velocity profile has a point");
    }
  }

  if (auto it = reply.files().find("profiles.csv"); it != reply.files().end()) {
    std::istringstream in(it->second);
    const auto lab = analysis::read_lab_profiles(in, "profiles.csv of job " + std::to_string(job.id()));
    DataFile data(out / "profiles.dat");
    auto snapshot = [&](const std::string& title, const std::vector<double>& h) {
      data.next_block(title);
      for (std::size_t i = 0; i < h.size(); ++i) data.point({lab.series.grid.r(i), h[i]});
    };
    if (auto settled = reply.files().find("settled_profile.csv"); settled != reply.files().end()) {
      std::istringstream settled_in(settled->second);
      const auto before = analysis::read_lab_profiles(settled_in, "settled_profile.csv");
      if (!before.series.h_mm.empty()) snapshot("settled, before shaking", before.series.h_mm.front());
    }
    // Up to six frames spread over the run, first and last included.
    constexpr std::size_t kSnapshots = 6;
    const std::size_t frames = lab.series.t_s.size();
    std::vector<std::size_t> picks;
    for (std::size_t k = 0; k < kSnapshots && frames > 0; ++k) {
      const std::size_t frame = k * (frames - 1) / (kSnapshots - 1);
      if (picks.empty() || picks.back() != frame) picks.push_back(frame);
    }
    std::vector<double> shown;
    for (auto frame : picks) shown.push_back(lab.series.t_s[frame]);
    const double gap = smallest_gap(shown);
    for (auto frame : picks) snapshot(time_label(lab.series.t_s[frame], gap), lab.series.h_mm[frame]);
    data.save();
    if (data.points() > 0) {
      script += header(add("profiles.png"), "surface profiles" + of_job, "r (mm)", "h (mm)");
      script += "set key outside right top vertical\nplot ";
      const auto titles = data.titles();
      for (std::size_t i = 0; i < titles.size(); ++i) {
        script += std::string(i ? ", " : "") + quoted(data.path().string()) + " index " + std::to_string(i) +
                  " using 1:2 with lines lw 2 title " + quoted(titles[i]);
      }
      script += "\n";
    }
  }
  if (plots.png.empty()) {
    throw std::runtime_error("job " + std::to_string(job.id()) + " stored nothing to plot (no measurements or profiles)");
  }
  const fs::path script_path = out / "plot.gp";
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  return plots;
}

std::vector<std::string> plot_table(const nlohmann::json& table, const std::string& value, const fs::path& out) {
  if (table["by"].size() != 1) throw std::invalid_argument("plot --table needs exactly one --by field (the x axis)");
  const std::string field = table["by"][0].get<std::string>();
  DataFile data(out / ("table_" + value + "_by_" + field + ".dat"));
  data.next_block(value);
  bool numeric = true;
  for (const auto& row : table["rows"]) {
    char* end = nullptr;
    const std::string key = row["key"][field].get<std::string>();
    std::strtod(key.c_str(), &end);
    numeric = numeric && *end == '\0' && !key.empty();
  }
  int index = 0;
  std::string tics;
  std::size_t single = 0;
  for (const auto& row : table["rows"]) {
    const std::string key = row["key"][field].get<std::string>();
    const double x = numeric ? std::strtod(key.c_str(), nullptr) : index;
    if (!numeric) tics += std::string(tics.empty() ? "" : ", ") + "\"" + key + "\" " + std::to_string(index);
    ++index;
    if (!row["values"].contains(value)) continue;
    const auto& v = row["values"][value];
    if (v["mean"].is_null()) continue;
    // Several fits: their sd; one: the fit's own standard error (0 where it has none).
    const auto n = v["n"].get<double>();
    double error = 0.0;
    if (!v["sd"].is_null()) error = v["sd"].get<double>();
    else if (v.contains("fit_error") && !v["fit_error"].is_null()) error = v["fit_error"].get<double>();
    single += n < 2 ? 1 : 0;
    data.point({x, v["mean"].get<double>(), error, n, static_cast<double>(row["count"].get<int>())});
  }
  if (data.points() == 0) {
    std::string known;
    for (const auto& column : table_columns()) known += (known.empty() ? "" : ", ") + column.key;
    throw std::runtime_error("no succeeded job has a value for " + value + " (e.g. " + known + ")");
  }
  data.save();
  const fs::path png = out / ("table_" + value + "_by_" + field + ".png");
  std::string script = "set terminal pngcairo noenhanced size 1000,640\nset grid\nset offsets graph 0.08, graph 0.08, graph 0.1, graph 0.1\n";
  if (!numeric) script += "set xtics (" + tics + ")\n";
  script += header(png, value + " against " + field + ": mean ± sd over the fits, n beside each point", field, value);
  script += "plot " + quoted(data.path().string()) + " using 1:2:3 with yerrorbars pt 7 title " +
            quoted(single > 0 ? "n >= 2: ± sd; n = 1: ± its fit's error" : "± sd over replicates") + ", " +
            quoted(data.path().string()) +
            " using 1:2:(sprintf('n=%d/%d', int($4), int($5))) with labels left offset char 1.5,0.6 notitle\n";
  const fs::path script_path = out / ("table_" + value + "_by_" + field + ".gp");
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  return {png.string()};
}

struct ExportOptions {
  CommonOptions common;
  std::int64_t id = 0;
  std::string out;
  std::string table_value;  // --table [VALUE]
  bool include_poor_fits = false;
  std::string by, value = "ndt_bulk.c", preset, mu;
  std::optional<double> reference_slope;
  unsigned dimension = 0;
  std::string snapshots;  // vtk or lammps
  std::string lammps_dir;
};

// The job's stored snapshots converted to `format` in dir; returns the files written.
std::vector<fs::path> export_snapshots(const CommonOptions& common, std::int64_t id, const std::string& format,
                                       const fs::path& dir) {
  SnapshotFiles files(dir, format);
  const auto reply = fetch_export(common, id, true, false);
  // In the order of their names, which is the order of their times.
  const std::map<std::string, std::string> sorted(reply.files().begin(), reply.files().end());
  for (const auto& [name, bytes] : sorted) files.write(stored_snapshot(name, bytes));
  return files.finish();
}

std::vector<fs::path> export_lammps(const CommonOptions& common, std::int64_t id, const fs::path& dir) {
  const auto reply = fetch_export(common, id, false, true);
  fs::create_directories(dir);
  std::vector<fs::path> written;
  for (const auto& [name, content] : reply.files()) {
    if (name != "pile.data" && name != "in.pile") throw std::runtime_error("pileflowd sent an unexpected file " + name);
    std::ofstream file(dir / name, std::ios::binary);
    file << content;
    if (!file) throw std::runtime_error("cannot write " + (dir / name).string());
    written.push_back(dir / name);
  }
  return written;
}

void register_export(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ExportOptions>();
  auto* command = app.add_subcommand("export", "write a succeeded job's CSV and JSON files to a directory");
  command->add_option("id", options->id, "job id")->required();
  command->add_option("--out", options->out, "directory (default: ./job-ID)");
  command->add_option("--snapshots", options->snapshots,
                      "also the job's grain snapshots into OUT/snapshots: vtk (.vtp per frame + snapshots.pvd, "
                      "ParaView) or lammps (dump text per frame, OVITO)")
      ->check(CLI::IsMember({"vtk", "lammps"}));
  command->add_option("--lammps", options->lammps_dir,
                      "also the settled pile as a LAMMPS data file and input script (pile.data, in.pile) into this directory");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      const auto reply = fetch_export(options->common, options->id);
      const fs::path out = options->out.empty() ? fs::path("job-" + std::to_string(options->id)) : fs::path(options->out);
      write_files(reply, out);
      nlohmann::json files = nlohmann::json::array();
      for (const auto& [name, content] : reply.files()) files.push_back((out / name).string());
      files.push_back((out / "job.json").string());
      if (fs::exists(out / "summary.json")) files.push_back((out / "summary.json").string());
      if (!options->snapshots.empty()) {
        for (const auto& f : export_snapshots(options->common, options->id, options->snapshots, out / "snapshots")) {
          files.push_back(f.string());
        }
      }
      if (!options->lammps_dir.empty()) {
        for (const auto& f : export_lammps(options->common, options->id, options->lammps_dir)) files.push_back(f.string());
      }
      if (options->common.json) {
        std::cout << nlohmann::json{{"id", options->id}, {"files", files}}.dump() << "\n";
      } else {
        for (const auto& file : files) std::cout << file.get<std::string>() << "\n";
      }
      return kExitOk;
    });
  });
}

void register_plot(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ExportOptions>();
  auto* command = app.add_subcommand("plot", "PNG plots of a job (ID), or of a table column against a condition (--table)");
  command->add_option("id", options->id, "job id");
  command->add_option("--out", options->out, "directory (default: ./job-ID or ./table)");
  auto* table_option = command->add_option(
      "--table", options->table_value,
      "plot a fitted value of `pileflow table` against its --by field; the value may follow (--table c), "
      "as --value gives it");
  table_option->expected(0, 1);
  command->add_option("--by", options->by, "with --table: the spec field on the x axis");
  command->add_option("--value", options->value, "with --table: the plotted value")->capture_default_str();
  command->add_option("--preset", options->preset, "with --table: only jobs built from this preset");
  command->add_flag("--include-poor-fits", options->include_poor_fits, "with --table: average fits with R² < 0 too");
  command->add_option("--mu", options->mu,
                      "with --table: the study table's value (pileflow table --mu): pooled, repose or a number; "
                      "--value then is c, c0, a, v_bar_ref or mu_free, with both errors as error bars");
  command->add_option("--reference-slope", options->reference_slope, "with --table --mu: where v_bar_ref is reported");
  command->add_option("--dimension", options->dimension, "with --table: only jobs of this dimension (2 or 3)");
  add_common_options(*command, options->common);
  command->callback([options, table_option, &exit_code] {
    run_guarded(exit_code, [&] {
      std::vector<std::string> pngs;
      std::vector<std::pair<std::string, std::string>> skipped;
      if (table_option->count() > 0) {
        if (!options->table_value.empty()) options->value = options->table_value;
        if (options->by.empty()) throw std::invalid_argument("plot --table needs --by FIELD");
        Connection connection(options->common.resolved());
        if (!options->mu.empty()) {
          const std::string value = study_value_name(options->value);
          const auto table = fetch_study_table(connection, {{options->by}, options->preset, options->mu,
                                                            options->reference_slope, options->dimension});
          const fs::path out = options->out.empty() ? fs::path("table") : fs::path(options->out);
          fs::create_directories(out);
          pngs = {plot_study_value(table, value, options->by, out).string()};
        } else {
          if (options->reference_slope) throw std::invalid_argument("--reference-slope needs --mu");
          proto::Request request;
          request.mutable_table()->add_by(options->by);
          request.mutable_table()->set_preset(options->preset);
          request.mutable_table()->set_dimension(options->dimension);
          const auto table = table_with_choice(nlohmann::json::parse(connection.call(request).table_json()),
                                               options->include_poor_fits);
          const fs::path out = options->out.empty() ? fs::path("table") : fs::path(options->out);
          fs::create_directories(out);
          pngs = plot_table(table, options->value, out);
        }
      } else {
        if (options->id <= 0) throw std::invalid_argument("plot needs a job ID, or --table --by FIELD");
        const auto reply = fetch_export(options->common, options->id);
        const fs::path out = options->out.empty() ? fs::path("job-" + std::to_string(options->id)) : fs::path(options->out);
        write_files(reply, out);
        auto plots = plot_job(reply, out);
        pngs = std::move(plots.png);
        skipped = std::move(plots.skipped);
      }
      if (options->common.json) {
        nlohmann::json not_drawn = nlohmann::json::array();
        for (const auto& [name, why] : skipped) not_drawn.push_back({{"png", name}, {"why", why}});
        std::cout << nlohmann::json{{"png", pngs}, {"skipped", not_drawn}}.dump() << "\n";
      } else {
        for (const auto& png : pngs) std::cout << png << "\n";
        for (const auto& [name, why] : skipped) std::cout << "skipped " << name << ": " << why << "\n";
      }
      return kExitOk;
    });
  });
}

const RegisterCommand export_command(register_export);
const RegisterCommand plot_command(register_plot);

}  // namespace
}  // namespace pileflow::client
